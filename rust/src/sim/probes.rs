//! Wave gauges (free-surface height at a horizontal position) and pressure
//! probes, sampled from the level set and the pressure field.

use crate::grid::{interpolate_component, Grid, Vector};

/// Height of the free surface in the vertical column of cells `column` (the
/// cell index of its bottom cell): the first crossing of the level set from
/// liquid to air going up from the bed, interpolated linearly. The bed is the
/// floor, or the top of the fixed solid the column starts in (`bed`: cell
/// fractions of fixed solids); a dry column reads the bed's height.
fn column_surface<const D: usize>(grid: &Grid<D>, phi: &[f64], bed: Option<&[f64]>, bottom: usize) -> f64 {
    let up = D - 1;
    let stride = grid.cell_stride(up);
    let z0 = grid.origin[up];
    let centre = |k: usize| z0 + (k as f64 + 0.5) * grid.dx;
    let nz = grid.n[up];
    let solid = |k: usize| bed.map_or(0.0, |s| s[bottom + k * stride]);
    let mut k0 = 0;
    while k0 < nz && solid(k0) >= 0.5 {
        k0 += 1;
    }
    if k0 == nz {
        return z0 + nz as f64 * grid.dx;
    }
    // A planar bed leaves `solid(k0) < 0.5` of the next cell inside it.
    let bed_top = z0 + (k0 as f64 + solid(k0)) * grid.dx;
    let first = phi[bottom + k0 * stride];
    if first >= 0.0 {
        return (centre(k0) - first).max(bed_top);
    }
    for k in k0 + 1..nz {
        let (below, here) = (phi[bottom + (k - 1) * stride], phi[bottom + k * stride]);
        if here >= 0.0 {
            return centre(k - 1) + grid.dx * (-below) / (here - below);
        }
    }
    z0 + nz as f64 * grid.dx
}

/// Free-surface height at horizontal position `at` (D - 1 coordinates),
/// interpolated between the neighbouring columns.
pub fn surface_height<const D: usize>(grid: &Grid<D>, phi: &[f64], bed: Option<&[f64]>, at: &[f64]) -> f64 {
    let mut x = Vector::<D>::zeros();
    for b in 0..D - 1 {
        x[b] = at[b];
    }
    let (lo, t) = grid.stencil(D, &x);
    let mut h = 0.0;
    for corner in 0..(1usize << (D - 1)) {
        let mut w = 1.0;
        let mut c = [0usize; D];
        for b in 0..D - 1 {
            let upper = (corner >> b) & 1 == 1;
            c[b] = (lo[b] + upper as usize).min(grid.n[b] - 1);
            w *= if upper { t[b] } else { 1.0 - t[b] };
        }
        if w > 0.0 {
            h += w * column_surface(grid, phi, bed, grid.cell_index(c));
        }
    }
    h
}

/// Pressure (Pa) at `x`, multilinear in the cell-centred field (air cells
/// hold zero, so a probe within half a cell of the surface reads low).
pub fn pressure_at<const D: usize>(grid: &Grid<D>, pressure: &[f64], x: &Vector<D>) -> f64 {
    interpolate_component(grid, D, pressure, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauge_reads_a_flat_and_a_sloping_surface() {
        let grid = Grid::<2>::new([10, 10], 0.1, Vector::<2>::zeros());
        // Surface z = 0.43 + 0.1 x, exact signed distance in z.
        let phi: Vec<f64> = (0..100)
            .map(|i| {
                let c = grid.cell_center(grid.cell_coords(i));
                c[1] - (0.43 + 0.1 * c[0])
            })
            .collect();
        for &x in &[0.25, 0.5, 0.71] {
            let h = surface_height(&grid, &phi, None, &[x]);
            assert!((h - (0.43 + 0.1 * x)).abs() < 1e-12, "{x}: {h}");
        }
    }

    #[test]
    fn gauge_over_a_solid_bed_reads_the_water_above_it() {
        let grid = Grid::<2>::new([4, 10], 0.1, Vector::<2>::zeros());
        // A bed 0.23 m high (cells 0 and 1 solid, cell 2 30% solid), water to 0.61 m.
        let bed: Vec<f64> = (0..40).map(|i| [1.0, 1.0, 0.3][..].get(grid.cell_coords(i)[1]).copied().unwrap_or(0.0)).collect();
        let surface = 0.61;
        // Inside the bed no liquid is marked: the level set reads air there.
        let phi: Vec<f64> = (0..40)
            .map(|i| {
                let c = grid.cell_coords(i);
                if c[1] < 2 {
                    0.05
                } else {
                    grid.cell_center(c)[1] - surface
                }
            })
            .collect();
        assert_eq!(surface_height(&grid, &phi, None, &[0.2]), 0.0, "without the bed the gauge stops at the solid");
        let h = surface_height(&grid, &phi, Some(&bed), &[0.2]);
        assert!((h - surface).abs() < 1e-12, "{h}");
        // A dry column over the bed reads the bed's top.
        let dry = vec![0.05; 40];
        let h = surface_height(&grid, &dry, Some(&bed), &[0.2]);
        assert!((h - 0.23).abs() < 1e-12, "{h}");
    }
}
