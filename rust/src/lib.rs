//! picin: the PICIN method (Kelly, Chen & Zang; Chen, Zang, Kelly, Williams &
//! Dimakopoulos) for incompressible free-surface flow, as a Rust core.
//!
//! One source serves 2D and 3D: every type is generic over `const D: usize`
//! (2 or 3). A step is assembled from the scene in [`sim::Simulation`]; the
//! physics lives in the modules below and the PyO3 bindings (feature `python`)
//! only translate.
#![warn(missing_docs)]

pub mod bench;
pub mod bodies;
pub mod checkpoint;
pub mod coupling;
pub mod density;
pub mod extrapolate;
pub mod geometry;
pub mod grid;
pub mod levelset;
pub mod multigrid;
pub mod particles;
pub mod pressure;
pub mod probes;
pub mod rng;
pub mod scene;
pub mod sim;
pub mod snapshot;
pub mod solids;
pub mod transfer;
pub mod viscosity;
pub mod waves;

#[cfg(feature = "python")]
mod bindings;

/// Crate version, written into every run's `summary.json`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
