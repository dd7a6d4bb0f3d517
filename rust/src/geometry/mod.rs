//! Exact geometry of fixed solids and rigid bodies: shapes (boxes, balls,
//! polygons, triangle meshes) with signed distance, mass properties and
//! surface samples (`shape`, `polygon`, `mesh`, the `bvh` their distance
//! queries use, `error` what can be wrong with them), and the cut-cell fractions of grid faces from signed
//! distances sampled at the nodes (`fractions`).

mod bvh;
mod error;
mod fractions;
mod mesh;
mod polygon;
mod shape;

pub use error::GeometryError;
pub(crate) use error::{degenerate, invalid};
pub use fractions::*;
pub use shape::*;
