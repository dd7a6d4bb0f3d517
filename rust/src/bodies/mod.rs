//! Rigid bodies and what couples them to the liquid: a body's spec, its rigid
//! motion and friction law (`rigid`), and `coupling`'s `Structure`, built from a
//! `StructureSpec`, which holds every object in the tank besides water (solids,
//! paddles, absorbers, bodies) and runs the explicit and implicit couplings and
//! the contacts.

pub mod coupling;
mod rigid;

pub use rigid::*;
