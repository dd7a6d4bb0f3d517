//! Everything that can be wrong with a shape the user gives, and the two
//! constructors the shapes' checks use.

use std::path::PathBuf;

/// Everything that can be wrong with a shape the user gives.
#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    /// The STL file cannot be opened or parsed.
    #[error("{}: cannot read STL: {source}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the reader said.
        source: std::io::Error,
    },
    /// An edge of the mesh does not belong to exactly two triangles.
    #[error("{what}: mesh is not closed: {problem}")]
    NotClosed {
        /// The file or shape.
        what: String,
        /// Which edge.
        problem: String,
    },
    /// The triangles cannot be oriented consistently (a Möbius-like surface).
    #[error("{what}: mesh is not orientable: {problem}")]
    NotOrientable {
        /// The file or shape.
        what: String,
        /// Where.
        problem: String,
    },
    /// Zero size, area or volume, or a self-intersecting polygon.
    #[error("{what}: degenerate shape: {problem}")]
    Degenerate {
        /// The file or shape.
        what: String,
        /// What is degenerate.
        problem: String,
    },
    /// A shape that exists in one dimension only, asked for in the other.
    #[error("{what}: only available in {expected}D, not in {got}D")]
    WrongDimension {
        /// The shape.
        what: String,
        /// The dimension it exists in.
        expected: usize,
        /// The dimension asked for.
        got: usize,
    },
    /// Ill-formed input: wrong number of coordinates, non-finite values,
    /// indices out of range, not exactly one shape given.
    #[error("{what}: {problem}")]
    Invalid {
        /// The file or shape.
        what: String,
        /// What is wrong.
        problem: String,
    },
}

pub(crate) fn invalid(what: &str, problem: impl Into<String>) -> GeometryError {
    GeometryError::Invalid { what: what.to_string(), problem: problem.into() }
}

pub(crate) fn degenerate(what: &str, problem: impl Into<String>) -> GeometryError {
    GeometryError::Degenerate { what: what.to_string(), problem: problem.into() }
}
