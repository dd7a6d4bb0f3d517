//! The liquid level set from the particles' volume fraction.
//!
//! The tent-kernel volume fraction `F` of a flat surface at signed height `d`
//! above a cell centre is the tent's cumulative integral,
//! `F = 1/2 + d/dx - sign(d) (d/dx)^2 / 2` for `|d| <= dx`. Inverting it gives
//! a signed distance that is exact for flat, uniformly filled surfaces and
//! smooth elsewhere; its zero crossing feeds the ghost-fluid fraction
//! (Gibou et al. 2002) of the pressure solve.

use rayon::prelude::*;

/// Signed distance (negative in the liquid), in units of `dx`, from a volume
/// fraction; clamped to [-1, 1] because only neighbours of the surface use it.
#[inline]
pub fn phi_from_fraction(f: f64) -> f64 {
    let f = f.clamp(0.0, 1.0);
    if f >= 0.5 {
        -(1.0 - (2.0 * (1.0 - f)).sqrt())
    } else {
        1.0 - (2.0 * f).sqrt()
    }
}

/// Fill `phi` (in metres) from the volume fraction.
pub fn level_set(fraction: &[f64], dx: f64, phi: &mut [f64]) {
    phi.par_iter_mut().zip(fraction.par_iter()).for_each(|(p, &f)| *p = dx * phi_from_fraction(f));
}

/// Fraction of a cell's volume that is liquid, from the level set at its
/// centre (exact for a flat surface crossing it).
#[inline]
pub fn cell_liquid_fraction(phi: f64, dx: f64) -> f64 {
    (0.5 - phi / dx).clamp(0.0, 1.0)
}

/// Ghost-fluid fraction of a liquid-air face: the distance from the liquid
/// cell centre to the surface over the cell spacing, kept away from zero so
/// the matrix stays well conditioned.
#[inline]
pub fn ghost_fraction(phi_liquid: f64, phi_air: f64) -> f64 {
    const THETA_MIN: f64 = 1e-2;
    (phi_liquid / (phi_liquid - phi_air)).max(THETA_MIN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inversion_is_exact_for_a_flat_surface() {
        for k in -10..=10 {
            let d = k as f64 / 10.0;
            let f = if d >= 0.0 { 0.5 + d - d * d / 2.0 } else { 0.5 + d + d * d / 2.0 };
            assert!((phi_from_fraction(f) + d).abs() < 1e-12, "d = {d}");
        }
        assert_eq!(phi_from_fraction(0.0), 1.0);
        assert_eq!(phi_from_fraction(1.3), -1.0);
    }

    #[test]
    fn ghost_fraction_is_the_distance_ratio() {
        assert!((ghost_fraction(-0.25, 0.75) - 0.25).abs() < 1e-15);
        assert_eq!(ghost_fraction(-1e-9, 1.0), 1e-2);
    }
}
