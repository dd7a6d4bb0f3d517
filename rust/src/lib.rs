//! picin: the PICIN method (Kelly, Chen & Zang; Chen, Zang, Kelly, Williams &
//! Dimakopoulos) for incompressible free-surface flow, as a Rust core.
//!
//! One source serves 2D and 3D: every type is generic over `const D: usize`
//! (2 or 3). The scene (`scene`, its format and validation) is turned into
//! what the physics reads by the build layer (`build`) alone; a step is
//! assembled from that plan in [`sim::Simulation`]; the physics lives in the
//! other modules and the PyO3 bindings (feature `python`) only translate.
#![warn(missing_docs)]
// An axis index names a component of several fields at once (`for a in 0..D`).
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod bodies;
pub mod build;
pub mod checkpoint;
pub mod fluid;
pub mod geometry;
pub mod grid;
pub mod math;
pub mod scene;
pub mod sim;
pub mod solids;
pub mod solve;
pub mod waves;

#[cfg(feature = "python")]
mod bindings;

/// Crate version, written into every run's `summary.json`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
