//! The run: what it reads, made once from the scene by `crate::build`
//! (`plan`), the time step assembled from it (`simulation`), what a frame
//! records (`snapshot`) and the gauges and probes (`probes`).

pub mod plan;
pub mod probes;
mod simulation;
pub mod snapshot;

pub use simulation::*;
