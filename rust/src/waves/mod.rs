//! Wave generation and absorption: what a paddle is asked for (`PaddleSpec`,
//! `WaveKind`), linear dispersion, Biesel's transfer functions, regular,
//! irregular (JONSWAP) and solitary paddle motions, active
//! absorption at the paddle, and the relaxation zones of passive absorbers;
//! second-order generation (Schäffer 1996) in `second_order`.

pub mod second_order;
mod wavemaker;

pub use wavemaker::*;
