//! Solid geometry on the MAC grid: cut-cell face and cell fractions of fixed
//! solids, paddles and held bodies (Batty, Bertails & Bridson 2007), the
//! particle kernel mass they leave open, and the pressure force on them.

use crate::geometry::{fraction_inside_segment, fraction_inside_square};
use crate::grid::{ravel, unravel, FaceField, Grid, Vector};
use rayon::prelude::*;

/// The part of the grid one object covers: faces and cells with a nonzero
/// fraction inside it.
#[derive(Clone, Debug)]
pub struct CutCells<const D: usize> {
    /// Per axis, `(face index, fraction of the face inside)`.
    pub faces: [Vec<(usize, f64)>; D],
    /// `(cell index, fraction of the cell's volume inside)`.
    pub cells: Vec<(usize, f64)>,
    /// Per axis, the faces on the tank's walls the object covers, with the
    /// fraction of their control volume (its part in the tank) inside: no
    /// flow crosses them, but they hold part of the object, so a body's
    /// inertia on the grid ([`crate::bodies::RigidBody::grid_inertia`]) counts them.
    pub wall_faces: [Vec<(usize, f64)>; D],
    /// The cells of the cut's box that its distance puts wholly outside the
    /// object ([`cut_cells_of_distance`]; none for other cuts).
    pub outside: CellsOutside<D>,
}

impl<const D: usize> CutCells<D> {
    /// Covers nothing.
    pub fn empty() -> Self {
        CutCells {
            faces: std::array::from_fn(|_| Vec::new()),
            cells: Vec::new(),
            wall_faces: std::array::from_fn(|_| Vec::new()),
            outside: CellsOutside::none(),
        }
    }
}

/// Cells of a box `lo + [0, dims)` each known to lie wholly outside an
/// object (every point of the closed cell at a positive distance), or not known to.
#[derive(Clone, Debug)]
pub struct CellsOutside<const D: usize> {
    lo: [usize; D],
    dims: [usize; D],
    outside: Vec<bool>,
}

impl<const D: usize> CellsOutside<D> {
    /// No cell known.
    pub fn none() -> Self {
        CellsOutside { lo: [0; D], dims: [0; D], outside: Vec::new() }
    }

    /// True when `x` lies in a cell known to be wholly outside: the object's
    /// signed distance is positive there.
    #[inline]
    pub fn holds(&self, grid: &Grid<D>, x: &Vector<D>) -> bool {
        let mut at = 0;
        let mut stride = 1;
        for a in 0..D {
            let g = ((x[a] - grid.origin[a]) / grid.dx).floor() - self.lo[a] as f64;
            if !(g >= 0.0 && g < self.dims[a] as f64) {
                return false;
            }
            at += g as usize * stride;
            stride *= self.dims[a];
        }
        self.outside[at]
    }
}

/// Cell box `[lo, hi]` (inclusive) that covers the world box `[lo, hi]` and one
/// cell more on each side, clamped to the grid.
pub fn cell_box<const D: usize>(grid: &Grid<D>, lo: &Vector<D>, hi: &Vector<D>) -> ([usize; D], [usize; D]) {
    let clamp = |v: f64, a: usize| v.clamp(0.0, (grid.n[a] - 1) as f64) as usize;
    let l = std::array::from_fn(|a| clamp(((lo[a] - grid.origin[a]) / grid.dx).floor() - 1.0, a));
    let h = std::array::from_fn(|a| clamp(((hi[a] - grid.origin[a]) / grid.dx).floor() + 1.0, a));
    (l, h)
}

/// Cut cells of an object with signed distance `sdf` (negative inside) whose
/// world bounding box is `[lo, hi]`, from the signed distance at the nodes of
/// a lattice `refine` times finer than the grid. Each sub-cell's fraction
/// inside comes from its corners (exact for planar boundaries in 2D; four
/// slices in 3D); a cell's fraction is the mean of its `refine^D` sub-cells,
/// and a face's that of its control volume, the cell-sized box centred on it
/// (Batty et al. 2007's variational weights). With `refine = 1` the control
/// volume is half of each of its two cells, so a face takes the mean of its
/// cells and a boundary that lies on a face closes it by half; with
/// `refine = 2` the control volume is whole sub-cells, and a face's fraction
/// is exact for a planar boundary.
pub fn cut_cells<const D: usize>(grid: &Grid<D>, lo: &Vector<D>, hi: &Vector<D>, refine: usize, sdf: impl Fn(&Vector<D>) -> f64 + Sync) -> CutCells<D> {
    cut_cells_with(grid, lo, hi, refine, sdf, false)
}

/// [`cut_cells`] of a true signed distance (1-Lipschitz, as a body's is):
/// the same cut, to the bit, from fewer evaluations. A block of cells whose
/// centre lies farther from the boundary than the block's half-diagonal is
/// wholly inside or outside, so its sub-cells are whole (fraction 1 or 0,
/// which [`cell_fraction_inside`] gives for corners of one sign whatever their
/// values); the distance is evaluated at the lattice nodes of the other cells
/// only, found by halving the box down to single cells near the boundary.
pub fn cut_cells_of_distance<const D: usize>(
    grid: &Grid<D>,
    lo: &Vector<D>,
    hi: &Vector<D>,
    refine: usize,
    sdf: impl Fn(&Vector<D>) -> f64 + Sync,
) -> CutCells<D> {
    cut_cells_with(grid, lo, hi, refine, sdf, true)
}

/// A cell of a cut's box: wholly outside, wholly inside, or near the boundary.
#[derive(Clone, Copy, PartialEq)]
enum Side {
    Outside,
    Inside,
    Near,
}

/// Each cell of the box of `cd` cells from `clo` as [`Side`] for the signed
/// distance `sdf` (1-Lipschitz): a block is decided by the distance at its
/// centre, or halved along its longest side.
fn sides_of_cells<const D: usize>(grid: &Grid<D>, clo: [usize; D], cd: [usize; D], sdf: &(impl Fn(&Vector<D>) -> f64 + Sync)) -> Vec<Side> {
    // Far beyond the rounding of a distance, far below a cell.
    let margin = 1e-6 * grid.dx;
    let mut side = vec![Side::Near; cd.iter().product()];
    let mut blocks: Vec<([usize; D], [usize; D])> = vec![([0; D], cd)];
    while let Some((b0, b1)) = blocks.pop() {
        let centre = grid.origin + Vector::<D>::from_fn(|a, _| (clo[a] as f64 + 0.5 * (b0[a] + b1[a]) as f64) * grid.dx);
        let half_diagonal = 0.5 * grid.dx * (0..D).map(|a| ((b1[a] - b0[a]) as f64).powi(2)).sum::<f64>().sqrt();
        let d = sdf(&centre);
        let decided = if d > half_diagonal + margin {
            Side::Outside
        } else if d < -(half_diagonal + margin) {
            Side::Inside
        } else {
            let longest = (0..D).max_by_key(|&a| b1[a] - b0[a]).expect("a dimension");
            if b1[longest] - b0[longest] > 1 {
                let (mut lower_end, mut upper_start) = (b1, b0);
                lower_end[longest] = (b0[longest] + b1[longest]) / 2;
                upper_start[longest] = lower_end[longest];
                blocks.push((b0, lower_end));
                blocks.push((upper_start, b1));
            }
            continue;
        };
        let dims: [usize; D] = std::array::from_fn(|a| b1[a] - b0[a]);
        for k in 0..dims.iter().product() {
            let o = unravel(dims, k);
            side[ravel(cd, std::array::from_fn(|a| b0[a] + o[a]))] = decided;
        }
    }
    side
}

fn cut_cells_with<const D: usize>(
    grid: &Grid<D>,
    lo: &Vector<D>,
    hi: &Vector<D>,
    refine: usize,
    sdf: impl Fn(&Vector<D>) -> f64 + Sync,
    lipschitz: bool,
) -> CutCells<D> {
    assert!(refine >= 1, "a lattice of at least one node a cell");
    let r = refine as isize;
    let (clo, chi) = cell_box(grid, lo, hi);
    let cd: [usize; D] = std::array::from_fn(|a| chi[a] - clo[a] + 1);
    let side = if lipschitz { sides_of_cells(grid, clo, cd, &sdf) } else { vec![Side::Near; cd.iter().product()] };
    // Nodes every dx / refine over cells clo..=chi.
    let nd: [usize; D] = std::array::from_fn(|a| refine * cd[a] + 1);
    let h = grid.dx / refine as f64;
    let tiny = 1e-9 * grid.dx;
    // A node's value is read only where a cell it bounds is near the boundary.
    let near_node = |c: [usize; D]| {
        (0..1usize << D).any(|k| {
            let mut cell = [0; D];
            for a in 0..D {
                let below = (k >> a) & 1 == 1;
                if below {
                    if !c[a].is_multiple_of(refine) || c[a] == 0 {
                        return false;
                    }
                    cell[a] = c[a] / refine - 1;
                } else {
                    if c[a] / refine >= cd[a] {
                        return false;
                    }
                    cell[a] = c[a] / refine;
                }
            }
            side[ravel(cd, cell)] == Side::Near
        })
    };
    let node_phi: Vec<f64> = (0..nd.iter().product())
        .into_par_iter()
        .map(|i| {
            let c = unravel(nd, i);
            if lipschitz && !near_node(c) {
                return f64::NAN;
            }
            let phi = sdf(&(grid.origin + Vector::<D>::from_fn(|a, _| (refine * clo[a] + c[a]) as f64 * h)));
            // A node on the boundary counts as inside, so a boundary along
            // grid lines gives whole cells, not corner triangles.
            if phi.abs() < tiny {
                -tiny
            } else {
                phi
            }
        })
        .collect();
    let sd: [usize; D] = std::array::from_fn(|a| nd[a] - 1);
    let sub: Vec<f64> = (0..sd.iter().product())
        .into_par_iter()
        .map(|i| {
            let c = unravel(sd, i);
            match side[ravel(cd, c.map(|v| v / refine))] {
                Side::Outside => 0.0,
                Side::Inside => 1.0,
                Side::Near => {
                    let corner = |k: usize| node_phi[ravel(nd, std::array::from_fn(|b| c[b] + ((k >> b) & 1)))];
                    cell_fraction_inside::<D>(corner)
                }
            }
        })
        .collect();
    // Mean of the sub-cells in the box from `s0` (sub-cell units) of `span`
    // sub-cells per axis, the first and last along `halved` (if any) at half
    // weight; sub-cells beyond the lattice are outside.
    let mean = |s0: [isize; D], span: [usize; D], halved: Option<usize>| -> f64 {
        let mut sum = 0.0;
        for k in 0..span.iter().product() {
            let o = unravel(span, k);
            let sc: [isize; D] = std::array::from_fn(|b| s0[b] + o[b] as isize);
            if (0..D).all(|b| sc[b] >= 0 && (sc[b] as usize) < sd[b]) {
                let v = sub[ravel(sd, sc.map(|v| v as usize))];
                sum += match halved {
                    Some(a) if o[a] == 0 || o[a] + 1 == span[a] => 0.5 * v,
                    _ => v,
                };
            }
        }
        sum / refine.pow(D as u32) as f64
    };
    let cells = (0..cd.iter().product())
        .filter_map(|i| {
            let l = unravel(cd, i);
            let frac = mean(std::array::from_fn(|b| r * l[b] as isize), [refine; D], None);
            (frac > 0.0).then(|| (grid.cell_index(std::array::from_fn(|b| l[b] + clo[b])), frac))
        })
        .collect();
    let mut wall_faces: [Vec<(usize, f64)>; D] = std::array::from_fn(|_| Vec::new());
    let faces: [Vec<(usize, f64)>; D] = std::array::from_fn(|a| {
        // Faces whose lower or upper cell lies in the box. Face c's
        // control volume runs from c - 1/2 to c + 1/2 cells along `a`: the
        // sub-cells from r c - r/2 (even r), or r c - (r + 1)/2 and one more
        // with both ends halved (odd r).
        let (back, span, halved) = if refine.is_multiple_of(2) { (r / 2, refine, None) } else { ((r + 1) / 2, refine + 1, Some(a)) };
        let mut out = Vec::new();
        let fd: [usize; D] = std::array::from_fn(|b| if b == a { cd[b] + 1 } else { cd[b] });
        for i in 0..fd.iter().product() {
            let l = unravel(fd, i);
            let c: [usize; D] = std::array::from_fn(|b| l[b] + clo[b]);
            let s0: [isize; D] = std::array::from_fn(|b| if b == a { r * l[b] as isize - back } else { r * l[b] as isize });
            let frac = mean(s0, std::array::from_fn(|b| if b == a { span } else { refine }), halved);
            if frac > 0.0 {
                let on_wall = c[a] == 0 || c[a] >= grid.n[a];
                if on_wall { &mut wall_faces[a] } else { &mut out }.push((grid.face_index(a, c), frac));
            }
        }
        out
    });
    let outside =
        if lipschitz { CellsOutside { lo: clo, dims: cd, outside: side.iter().map(|&s| s == Side::Outside).collect() } } else { CellsOutside::none() };
    CutCells { faces, cells, wall_faces, outside }
}

/// Volume fraction of a cell inside, from the signed distance at its `2^D`
/// corners (`corner(k)`, bit `b` of `k` the offset along axis `b`).
#[inline]
fn cell_fraction_inside<const D: usize>(corner: impl Fn(usize) -> f64) -> f64 {
    match D {
        1 => fraction_inside_segment(corner(0), corner(1)),
        2 => fraction_inside_square([corner(0), corner(1), corner(2), corner(3)]),
        _ => {
            // Midpoint rule over four slices; the distance is linear along
            // each vertical edge for a plane, so each slice is exact.
            const SLICES: usize = 4;
            (0..SLICES)
                .map(|s| {
                    let t = (s as f64 + 0.5) / SLICES as f64;
                    let at = |k: usize| (1.0 - t) * corner(k) + t * corner(k + 4);
                    fraction_inside_square([at(0), at(1), at(2), at(3)])
                })
                .sum::<f64>()
                / SLICES as f64
        }
    }
}

/// Close the faces an object covers: `open = max(open - inside, 0)`.
/// Objects that touch without overlapping (a body resting on a solid) add
/// their closures, as their volumes add in each face's control volume: a
/// contact along a cell seals it, where `min(open, 1 - inside)` would leave
/// an open film between them. A face left open by less than
/// [`MIN_OPEN_FRACTION`] (the rounding of two closures that sum to one, or
/// a gap a thousandth of a cell thin) is closed: it would couple a sealed
/// pocket to the water outside by a vanishing weight and make the pressure
/// there arbitrary.
pub fn close_faces<const D: usize>(cut: &CutCells<D>, open: &mut FaceField<D>) {
    for a in 0..D {
        for &(f, inside) in &cut.faces[a] {
            let o = open.comp[a][f] - inside;
            open.comp[a][f] = if o < MIN_OPEN_FRACTION { 0.0 } else { o };
        }
    }
}

/// Where an object would leave a face open by less than
/// [`MIN_OPEN_FRACTION`] (which [`close_faces`] then closes), it takes that
/// sliver into its own fraction, so that its closures and the open part still
/// sum to what was open: the flux of its motion through the face and the
/// pressure on it see the face as closed as the water does. For a body coupled
/// into the pressure solve this keeps a neutral body in still water at rest.
pub fn take_slivers<const D: usize>(cut: &mut CutCells<D>, open: &FaceField<D>) {
    for a in 0..D {
        for (f, inside) in &mut cut.faces[a] {
            let o = open.comp[a][*f];
            if (0.0..MIN_OPEN_FRACTION).contains(&(o - *inside)) {
                *inside = o;
            }
        }
    }
}

/// Smallest open fraction a face keeps.
pub const MIN_OPEN_FRACTION: f64 = 1e-3;

/// Tent-kernel mass of each cell in the box `[lo, hi]` that lies in open
/// space, `sum_o w_o (1 - solid(c + o))` with `w = 3/4` for the cell and `1/8`
/// for each neighbour per axis; outside the tank counts as solid, so a full
/// cell against a wall reads `0.875` per wall, as the open tank did.
pub fn open_kernel_mass<const D: usize>(grid: &Grid<D>, solid: &[f64], lo: [usize; D], hi: [usize; D], out: &mut [f64]) {
    fill_box(grid, lo, hi, out, |c| {
        let mut sum = 0.0;
        kernel_neighbours(grid, c, |nb, w| sum += w * (1.0 - solid[nb]).max(0.0));
        sum
    });
}

/// `out[c] = value(c)` for each cell `c` of the box `[lo, hi]`, in parallel.
fn fill_box<const D: usize>(grid: &Grid<D>, lo: [usize; D], hi: [usize; D], out: &mut [f64], value: impl Fn([usize; D]) -> f64 + Sync) {
    fill_box_where(grid, lo, hi, out, |c| Some(value(c)));
}

/// As [`fill_box`], leaving `out[c]` as it is where `value(c)` is `None`.
fn fill_box_where<const D: usize>(grid: &Grid<D>, lo: [usize; D], hi: [usize; D], out: &mut [f64], value: impl Fn([usize; D]) -> Option<f64> + Sync) {
    let dims: [usize; D] = std::array::from_fn(|a| hi[a] - lo[a] + 1);
    let count: usize = dims.iter().product();
    let values: Vec<(usize, f64)> = (0..count)
        .into_par_iter()
        .filter_map(|i| {
            let l = unravel(dims, i);
            let c: [usize; D] = std::array::from_fn(|a| l[a] + lo[a]);
            value(c).map(|v| (grid.cell_index(c), v))
        })
        .collect();
    for (i, v) in values {
        out[i] = v;
    }
}

/// As [`open_kernel_mass`], from the particles' seeding lattice (the
/// `per_axis^D` sub-cell centres of each cell) instead of the open volume:
/// the tent weights at the lattice points that `occupied` leaves open, over
/// `per_axis^D`; a full, unjittered liquid then reads exactly 1 everywhere,
/// also in cells whose open sliver holds no lattice point. `occupied` is
/// asked only in cells that `solid` cuts (`0 < solid < 1`), once per point;
/// cells that `solid` fills hold none, open cells all.
pub fn lattice_kernel_mass<const D: usize>(
    grid: &Grid<D>,
    per_axis: usize,
    solid: &[f64],
    lo: [usize; D],
    hi: [usize; D],
    occupied: impl Fn(&Vector<D>) -> bool + Sync,
    out: &mut [f64],
) {
    lattice_kernel_mass_where(grid, per_axis, solid, lo, hi, occupied, |_| false, None, out);
}

/// [`lattice_kernel_mass`] in the box `[lo, hi]` but for the cells where
/// `keep(c)` (left as they are), and where `open_mass` is given, read from it
/// at every cell whose kernel holds no solid: there the sum runs over the
/// same points with the same weights as in the mass measured with no solid
/// in reach, so it is that mass to the bit. A body cuts a few cells of its
/// box; the rest of the box costs a look at its kernel's solid fractions
/// instead of `3^D per_axis^D` tent weights.
#[allow(clippy::too_many_arguments)]
pub fn lattice_kernel_mass_where<const D: usize>(
    grid: &Grid<D>,
    per_axis: usize,
    solid: &[f64],
    lo: [usize; D],
    hi: [usize; D],
    occupied: impl Fn(&Vector<D>) -> bool + Sync,
    keep: impl Fn([usize; D]) -> bool + Sync,
    open_mass: Option<&[f64]>,
    out: &mut [f64],
) {
    let per_cell = per_axis.pow(D as u32);
    let s = grid.dx / per_axis as f64;
    let inv_dx = 1.0 / grid.dx;
    let point = |cell: usize, sub: usize| {
        let mut x = grid.cell_center(grid.cell_coords(cell)).add_scalar(-0.5 * grid.dx);
        let mut k = sub;
        for b in 0..D {
            x[b] += ((k % per_axis) as f64 + 0.5) * s;
            k /= per_axis;
        }
        x
    };
    // The open points of the cut cells within one cell of the box.
    let (elo, ehi): ([usize; D], [usize; D]) = (lo.map(|v| v.saturating_sub(1)), std::array::from_fn(|a| (hi[a] + 1).min(grid.n[a] - 1)));
    let edims: [usize; D] = std::array::from_fn(|a| ehi[a] - elo[a] + 1);
    let ecount: usize = edims.iter().product();
    let cut_open: std::collections::HashMap<usize, Vec<bool>> = (0..ecount)
        .into_par_iter()
        .filter_map(|i| {
            let l = unravel(edims, i);
            let cell = grid.cell_index(std::array::from_fn(|a| l[a] + elo[a]));
            (solid[cell] > 0.0 && solid[cell] < 1.0).then(|| (cell, (0..per_cell).map(|sub| !occupied(&point(cell, sub))).collect()))
        })
        .collect();
    fill_box_where(grid, lo, hi, out, |c| {
        if keep(c) {
            return None;
        }
        if let Some(open_mass) = open_mass {
            let mut any_solid = false;
            kernel_neighbours(grid, c, |nb, _| any_solid |= solid[nb] > 0.0);
            if !any_solid {
                return Some(open_mass[grid.cell_index(c)]);
            }
        }
        let node = grid.cell_center(c);
        let mut sum = 0.0;
        kernel_neighbours(grid, c, |nb, _| {
            if solid[nb] >= 1.0 {
                return;
            }
            let open = cut_open.get(&nb);
            for sub in 0..per_cell {
                if open.is_some_and(|o| !o[sub]) {
                    continue;
                }
                let x = point(nb, sub);
                sum += (0..D).map(|b| (1.0 - (x[b] - node[b]).abs() * inv_dx).max(0.0)).product::<f64>();
            }
        });
        Some(sum / per_cell as f64)
    });
}

/// Add the tent-kernel volume of an object's cells to a particle volume
/// fraction (unnormalised), so the object counts as liquid there.
pub fn add_kernel_volume<const D: usize>(grid: &Grid<D>, cut: &CutCells<D>, fraction: &mut [f64]) {
    for &(cell, inside) in &cut.cells {
        kernel_neighbours(grid, grid.cell_coords(cell), |nb, w| fraction[nb] += inside * w);
    }
}

/// The cells within the tent kernel of cell `c` and the kernel's mass in
/// each: `3/4` for the cell and `1/8` for each neighbour per axis (the
/// integral of the tent over a cell); cells beyond the tank are skipped.
#[inline]
fn kernel_neighbours<const D: usize>(grid: &Grid<D>, c: [usize; D], mut visit: impl FnMut(usize, f64)) {
    for k in 0..3usize.pow(D as u32) {
        let mut w = 1.0;
        let mut nb = c;
        let mut rest = k;
        let mut outside = false;
        for a in 0..D {
            let o = rest % 3;
            rest /= 3;
            w *= if o == 1 { 0.75 } else { 0.125 };
            match o {
                0 if c[a] == 0 => outside = true,
                0 => nb[a] -= 1,
                2 if c[a] + 1 == grid.n[a] => outside = true,
                2 => nb[a] += 1,
                _ => {}
            }
        }
        if !outside {
            visit(grid.cell_index(nb), w);
        }
    }
}

/// Pressure force on an object from its cut faces: `F_a = sum_f B_f (p_lo -
/// p_hi) dA`, the discrete surface integral of `-p n` consistent with the
/// cut-cell divergence (`B` the fraction inside, `p` zero off the liquid).
pub fn pressure_force<const D: usize>(grid: &Grid<D>, cut: &CutCells<D>, pressure: &[f64], center: &Vector<D>) -> (Vector<D>, nalgebra::Vector3<f64>) {
    let area = grid.dx.powi(D as i32 - 1);
    let mut force = Vector::<D>::zeros();
    let mut torque = nalgebra::Vector3::zeros();
    for a in 0..D {
        for &(f, inside) in &cut.faces[a] {
            let c = grid.face_coords(a, f);
            if c[a] == 0 || c[a] == grid.n[a] {
                continue;
            }
            let hi = grid.cell_index(c);
            let lo = hi - grid.cell_stride(a);
            let fa = inside * (pressure[lo] - pressure[hi]) * area;
            force[a] += fa;
            let r = grid.face_center(a, c) - center;
            let mut r3 = nalgebra::Vector3::zeros();
            let mut f3 = nalgebra::Vector3::zeros();
            for b in 0..D {
                r3[b] = r[b];
            }
            f3[a] = fa;
            torque += r3.cross(&f3);
        }
    }
    (force, torque)
}

/// A face where a fixed solid meets the tank's walls: what
/// [`pressure_force_on_fixed`] closes the solid's load with.
#[derive(Clone, Copy, Debug)]
pub struct WallClosure {
    /// Axis the face is normal to.
    pub axis: usize,
    /// Face index along `axis`.
    pub face: usize,
    /// The cell beside it in the tank.
    pub cell: usize,
    /// The solid's fraction of that cell.
    pub fraction: f64,
}

/// The faces where a fixed solid's cut meets the tank's walls.
pub fn wall_closures<const D: usize>(grid: &Grid<D>, cut: &CutCells<D>) -> Vec<WallClosure> {
    let fraction: std::collections::HashMap<usize, f64> = cut.cells.iter().copied().collect();
    let mut out = Vec::new();
    for a in 0..D {
        for &(f, _) in &cut.wall_faces[a] {
            let mut c = grid.face_coords(a, f);
            if c[a] == grid.n[a] {
                c[a] -= 1;
            }
            let cell = grid.cell_index(c);
            if let Some(&beta) = fraction.get(&cell) {
                out.push(WallClosure { axis: a, face: f, cell, fraction: beta });
            }
        }
    }
    out
}

/// Pressure force and torque (about `center`) on a fixed solid: the
/// [`pressure_force`] of its cut faces, closed at the tank's walls. Liquid
/// that joins the cut cells of a solid carries the fluid's pressure to where
/// the solid meets a wall; `pressure_force` skips the wall's faces, so the
/// pressure's gradient along the solid's cut cells sums to a load that no
/// water exerts (a wall standing on the floor in still water of depth h:
/// a lift of `rho g h dx` per metre). Each wall face closes that sum with zero
/// pressure beyond the wall, weighted by the solid's fraction of the cell
/// beside it (`closures` from [`wall_closures`]).
pub fn pressure_force_on_fixed<const D: usize>(
    grid: &Grid<D>,
    cut: &CutCells<D>,
    closures: &[WallClosure],
    pressure: &[f64],
    center: &Vector<D>,
) -> (Vector<D>, nalgebra::Vector3<f64>) {
    let (mut force, mut torque) = pressure_force(grid, cut, pressure, center);
    let area = grid.dx.powi(D as i32 - 1);
    for &WallClosure { axis: a, face, cell, fraction: beta } in closures {
        let c = grid.face_coords(a, face);
        // Outside is the low side of a face on the low wall, the high side on the high one.
        let fa = if c[a] == 0 { -beta * pressure[cell] } else { beta * pressure[cell] } * area;
        force[a] += fa;
        let r = grid.face_center(a, c) - center;
        let r3 = nalgebra::Vector3::from_fn(|b, _| if b < D { r[b] } else { 0.0 });
        let f3 = nalgebra::Vector3::from_fn(|b, _| if b == a { fa } else { 0.0 });
        torque += r3.cross(&f3);
    }
    (force, torque)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_plane_fractions_are_exact() {
        let g = Grid::<2>::new([8, 8], 0.125, Vector::<2>::zeros());
        // Solid below z = 0.3 + 0.2 x (a straight slope).
        let below = |x: f64| 0.3 + 0.2 * x;
        let cut = cut_cells(&g, &Vector::<2>::new(0.0, 0.0), &Vector::<2>::new(1.0, 1.0), 1, |x| (x[1] - below(x[0])) / (1.0f64 + 0.04).sqrt());
        let mut total = 0.0;
        for &(i, frac) in &cut.cells {
            // Area under the slope within the cell, by fine quadrature of the clipped height.
            let c = g.cell_coords(i);
            let (x0, z0) = (c[0] as f64 * g.dx, c[1] as f64 * g.dx);
            let m = 2000;
            let exact: f64 = (0..m).map(|k| ((below(x0 + (k as f64 + 0.5) * g.dx / m as f64) - z0) / g.dx).clamp(0.0, 1.0)).sum::<f64>() / m as f64;
            assert!((frac - exact).abs() < 1e-6, "cell {c:?}: {frac} vs {exact}");
            total += frac * g.dx * g.dx;
        }
        assert!((total - 0.4).abs() < 1e-6, "area under the slope {total}");
    }

    #[test]
    fn a_wall_on_the_floor_carries_the_hydrostatic_push_and_no_lift() {
        // A wall x in [0.5, 0.75] through the floor and lid, water of depth h on
        // its left; the column of the wall's cells beside the water holds the
        // water's pressure (joined to the liquid), the rest of the wall none.
        let (dx, h, rho_g) = (0.125, 0.75, 9810.0);
        let g = Grid::<2>::new([8, 8], dx, Vector::<2>::zeros());
        let (lo, hi) = (Vector::<2>::new(0.5, -0.25), Vector::<2>::new(0.75, 1.25));
        let sdf = |x: &Vector<2>| (0.5 - x[0]).max(x[0] - 0.75).max(-0.25 - x[1]).max(x[1] - 1.25);
        let cut = cut_cells(&g, &lo, &hi, 1, sdf);
        let pressure: Vec<f64> = (0..64)
            .map(|i| {
                let c = g.cell_coords(i);
                let z = g.cell_center(c)[1];
                if c[0] <= 4 && z < h {
                    rho_g * (h - z)
                } else {
                    0.0
                }
            })
            .collect();
        let heel = Vector::<2>::new(0.75, 0.0);
        let (open, _) = pressure_force(&g, &cut, &pressure, &heel);
        let (f, m) = pressure_force_on_fixed(&g, &cut, &wall_closures(&g, &cut), &pressure, &heel);
        // Midpoint rule: exact for the linear pressure, second order for its moment.
        let push = rho_g * h * h / 2.0;
        let moment: f64 = (0..6)
            .map(|k| {
                let z = (k as f64 + 0.5) * dx;
                -z * rho_g * (h - z) * dx
            })
            .sum();
        println!("wall: fx {} vs {push}, fz {} (unclosed {}), moment {} vs {moment}", f[0], f[1], open[1], m[2]);
        assert!((f[0] - push).abs() < 1e-9 * push && f[1].abs() < 1e-9 * push, "{f}");
        assert!((m[2] - moment).abs() < 1e-9 * push, "{} vs {moment}", m[2]);
        assert!(open[1] > 0.5 * rho_g * h * dx, "without the closure the joined column lifts the wall: {}", open[1]);
    }

    #[test]
    fn half_cell_lattice_gives_each_face_its_own_control_volume() {
        // A slope: on the half-cell lattice every face's fraction is that of
        // the cell-sized box centred on it (exact for a plane in 2D), and the
        // cells agree with the plain lattice's.
        let g = Grid::<2>::new([8, 8], 0.125, Vector::<2>::zeros());
        let below = |x: f64| 0.3 + 0.2 * x;
        let sdf = |x: &Vector<2>| (x[1] - below(x[0])) / (1.0f64 + 0.04).sqrt();
        let (lo, hi) = (Vector::<2>::new(0.0, 0.0), Vector::<2>::new(1.0, 1.0));
        let (plain, fine) = (cut_cells(&g, &lo, &hi, 1, sdf), cut_cells(&g, &lo, &hi, 2, sdf));
        assert_eq!(plain.cells.len(), fine.cells.len());
        for (p, f) in plain.cells.iter().zip(&fine.cells) {
            // Up to the 1e-9 dx by which a node on the boundary counts as inside.
            assert!(p.0 == f.0 && (p.1 - f.1).abs() < 1e-8, "cell {p:?} vs {f:?}");
        }
        // Fraction of the box [x0, x0 + dx] x [z0, z0 + dx] under the slope, by quadrature.
        let under = |x0: f64, z0: f64| {
            let m = 2000;
            (0..m).map(|k| ((below(x0 + (k as f64 + 0.5) * g.dx / m as f64) - z0) / g.dx).clamp(0.0, 1.0)).sum::<f64>() / m as f64
        };
        for a in 0..2 {
            assert!(!fine.faces[a].is_empty());
            for &(f, frac) in &fine.faces[a] {
                let x = g.face_center(a, g.face_coords(a, f));
                let exact = under(x[0] - 0.5 * g.dx, x[1] - 0.5 * g.dx);
                assert!((frac - exact).abs() < 1e-6, "axis {a} face at {x:?}: {frac} vs {exact}");
            }
        }
    }

    #[test]
    fn kernel_mass_matches_the_open_tank() {
        let g = Grid::<2>::new([5, 4], 0.1, Vector::<2>::zeros());
        let solid = vec![0.0; g.num_cells()];
        let mut out = vec![0.0; g.num_cells()];
        open_kernel_mass(&g, &solid, [0, 0], [4, 3], &mut out);
        assert!((out[g.cell_index([0, 0])] - 0.875 * 0.875).abs() < 1e-15);
        assert!((out[g.cell_index([2, 0])] - 0.875).abs() < 1e-15);
        assert!((out[g.cell_index([2, 2])] - 1.0).abs() < 1e-15);
    }

    /// The lattice kernel mass matches the open tank's where nothing is
    /// solid, and normalises an unjittered full liquid to exactly 1 beside a
    /// solid, also in a cell whose open sliver holds no lattice point (the
    /// open volume's mass reads that one about half empty).
    #[test]
    fn lattice_kernel_mass_normalises_a_full_lattice_to_one() {
        use crate::fluid::particles::{Particles, SortScratch};
        let g = Grid::<2>::new([8, 6], 0.1, Vector::<2>::zeros());
        let mut out = vec![0.0; g.num_cells()];
        lattice_kernel_mass(&g, 2, &vec![0.0; g.num_cells()], [0, 0], [7, 5], |_| false, &mut out);
        assert!((out[g.cell_index([0, 0])] - 0.875 * 0.875).abs() < 1e-15);
        assert!((out[g.cell_index([3, 0])] - 0.875).abs() < 1e-15);
        assert!((out[g.cell_index([3, 3])] - 1.0).abs() < 1e-15);
        // A wall at x = 0.38: cell 3 (0.3 to 0.4) is 80% solid, its lattice points (0.325, 0.375) inside.
        let inside = |x: &Vector<2>| x[0] < 0.38;
        let solid: Vec<f64> = (0..g.num_cells())
            .map(|i| {
                let c = g.cell_coords(i);
                if c[0] < 3 {
                    1.0
                } else if c[0] == 3 {
                    0.8
                } else {
                    0.0
                }
            })
            .collect();
        lattice_kernel_mass(&g, 2, &solid, [0, 0], [7, 5], inside, &mut out);
        let parts = Particles::seed_jittered(&g, 2, 0, false, 0.0, |x| !inside(x));
        let (mut start, mut scratch) = (Vec::new(), SortScratch::default());
        let mut parts = parts;
        parts.sort_by_cell(&g, &mut start, &mut scratch);
        let mut fraction = vec![0.0; g.num_cells()];
        crate::fluid::transfer::volume_fraction(&g, &parts, &start, 4, false, &mut fraction);
        let mut open = vec![0.0; g.num_cells()];
        open_kernel_mass(&g, &solid, [0, 0], [7, 5], &mut open);
        let sliver = g.cell_index([3, 3]);
        eprintln!("sliver cell: lattice mass {:.4}, open-volume mass {:.4}, raw fraction {:.4}", out[sliver], open[sliver], fraction[sliver]);
        for i in 0..g.num_cells() {
            if out[i] > 0.0 {
                assert!((fraction[i] / out[i] - 1.0).abs() < 1e-12, "cell {:?}: {}", g.cell_coords(i), fraction[i] / out[i]);
            }
        }
        assert!(fraction[sliver] / open[sliver] < 0.7);
    }

    /// Exactly the same cut (indices and fractions to the bit) from the
    /// distance at fewer points, for bodies turned off the grid's axes, in 2D
    /// and 3D, on both lattices, one of them through the tank's walls.
    #[test]
    fn a_cut_by_distance_is_the_full_cut_to_the_bit() {
        use crate::bodies::{BodySpec, RigidBody};
        use crate::geometry::Shape;
        use nalgebra::{UnitQuaternion, Vector3};
        use std::sync::atomic::{AtomicUsize, Ordering};
        fn same<const D: usize>(a: &CutCells<D>, b: &CutCells<D>) -> bool {
            let bits = |v: &[(usize, f64)]| v.iter().map(|&(i, f)| (i, f.to_bits())).collect::<Vec<_>>();
            bits(&a.cells) == bits(&b.cells) && (0..D).all(|k| bits(&a.faces[k]) == bits(&b.faces[k]) && bits(&a.wall_faces[k]) == bits(&b.wall_faces[k]))
        }
        fn check<const D: usize>(grid: &Grid<D>, b: &RigidBody<D>, refine: usize) {
            let (lo, hi) = b.bounds();
            let (full, by_distance) = (AtomicUsize::new(0), AtomicUsize::new(0));
            let count = |n: &AtomicUsize, x: &Vector<D>| {
                n.fetch_add(1, Ordering::Relaxed);
                b.signed_distance(x)
            };
            let a = cut_cells(grid, &lo, &hi, refine, |x| count(&full, x));
            let c = cut_cells_of_distance(grid, &lo, &hi, refine, |x| count(&by_distance, x));
            println!(
                "{} in {D}D, lattice {refine}: {} cells cut, distance at {} points, by distance {}",
                b.name,
                a.cells.len(),
                full.into_inner(),
                by_distance.into_inner()
            );
            assert!(!a.cells.is_empty() && same(&a, &c), "{} in {D}D, lattice {refine}", b.name);
            // The cells it finds clear of the body are: at every point of a fine lattice over them.
            let mut clear = 0;
            for i in 0..grid.num_cells() {
                let corner = grid.cell_center(grid.cell_coords(i)).add_scalar(-0.5 * grid.dx);
                let points: Vec<Vector<D>> =
                    (0..5usize.pow(D as u32)).map(|k| corner + Vector::<D>::from_fn(|a, _| ((k / 5usize.pow(a as u32)) % 5) as f64 * 0.25 * grid.dx)).collect();
                if c.outside.holds(grid, &grid.cell_center(grid.cell_coords(i))) {
                    clear += 1;
                    assert!(points.iter().all(|x| b.signed_distance(x) > 0.0), "{}: cell {:?}", b.name, grid.cell_coords(i));
                }
            }
            assert!(clear > 0 && a.outside.outside.is_empty());
        }
        let turn = |angle: f64, axis: Vector3<f64>| UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle);
        let g2 = Grid::<2>::new([40, 30], 0.025, Vector::<2>::zeros());
        let triangle = Shape::<2>::polygon(vec![[-0.12, -0.08], [0.15, -0.05], [0.0, 0.13]]).unwrap();
        for (name, shape, at) in [
            ("box", Shape::<2>::cuboid(Vector::<2>::new(0.2, 0.07)), Vector::<2>::new(0.5, 0.4)),
            ("ball", Shape::<2>::ball(0.11), Vector::<2>::new(0.3, 0.5)),
            ("triangle", triangle, Vector::<2>::new(0.06, 0.1)),
        ] {
            let spec = BodySpec { orientation: turn(0.37, Vector3::z()), ..BodySpec::at_rest(name, shape, 500.0, at) };
            let b = RigidBody::new(spec, g2.dx);
            for refine in [1, 2] {
                check(&g2, &b, refine);
            }
        }
        let g3 = Grid::<3>::new([20, 16, 18], 0.05, Vector::<3>::zeros());
        let v = vec![[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0], [0.0, 0.15, 0.0], [0.0, -0.15, 0.0], [0.0, 0.0, 0.25], [0.0, 0.0, -0.25]];
        let t = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
        for (name, shape) in [("cuboid", Shape::<3>::cuboid(Vector::<3>::new(0.2, 0.1, 0.06))), ("octahedron", Shape::<3>::mesh(v, t).unwrap())] {
            let spec =
                BodySpec { orientation: turn(0.6, Vector3::new(1.0, -2.0, 0.5)), ..BodySpec::at_rest(name, shape, 800.0, Vector::<3>::new(0.47, 0.4, 0.21)) };
            check(&g3, &RigidBody::new(spec, g3.dx), 2);
        }
    }

    #[test]
    fn hydrostatic_force_on_a_submerged_box_is_archimedes() {
        // p = rho g (h - z) on every cell; a box fully inside: net force = rho g V up.
        let g = Grid::<2>::new([40, 40], 0.025, Vector::<2>::zeros());
        let (rho, grav, h) = (1000.0, 9.81, 1.0);
        let pressure: Vec<f64> = (0..g.num_cells()).map(|i| rho * grav * (h - g.cell_center(g.cell_coords(i))[1])).collect();
        let (lo, hi) = (Vector::<2>::new(0.3, 0.2), Vector::<2>::new(0.6, 0.45));
        let centre = (lo + hi) * 0.5;
        let half = (hi - lo) * 0.5;
        let cut = cut_cells(&g, &lo, &hi, 1, |x| {
            let q = (x - centre).abs() - half;
            q.map(|v| v.max(0.0)).norm() + q.max().min(0.0)
        });
        let (f, _) = pressure_force(&g, &cut, &pressure, &centre);
        let v = 0.3 * 0.25;
        assert!(f[0].abs() < 1e-9, "{f}");
        assert!((f[1] - rho * grav * v).abs() < 1e-6 * rho * grav * v, "{f} vs {}", rho * grav * v);
    }

    #[test]
    fn a_box_resting_on_another_seals_the_contact() {
        // Contact line at z = 5.37 dx, off the grid lines: the faces of the
        // cells it crosses under the upper box close, which `min(open, 1 -
        // inside)` would leave 37% open.
        let g = Grid::<2>::new([16, 16], 0.0625, Vector::<2>::zeros());
        let z = 5.37 * g.dx;
        let boxed = |lo: Vector<2>, hi: Vector<2>| {
            let (centre, half) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
            cut_cells(&g, &lo, &hi, 1, move |x| {
                let q = (x - centre).abs() - half;
                q.map(|v| v.max(0.0)).norm() + q.max().min(0.0)
            })
        };
        let lower = boxed(Vector::<2>::new(0.1, 0.0), Vector::<2>::new(0.9, z));
        let upper = boxed(Vector::<2>::new(0.3, z), Vector::<2>::new(0.7, 0.6));
        let mut open = FaceField::open_tank(&g);
        close_faces(&lower, &mut open);
        close_faces(&upper, &mut open);
        let row = (z / g.dx).floor() as usize;
        // Cells 6 to 9 lie under the upper box, clear of its corners (where
        // the distance is not linear between nodes).
        for i in 6..10 {
            assert_eq!(open.comp[1][g.face_index(1, [i, row])], 0.0, "lower face of cell {i}");
            assert_eq!(open.comp[1][g.face_index(1, [i, row + 1])], 0.0, "upper face of cell {i}");
            if i > 6 {
                assert_eq!(open.comp[0][g.face_index(0, [i, row])], 0.0, "side face of cell {i}");
            }
        }
        // Beside the upper box the lower one's top stays open as before.
        let beside = open.comp[1][g.face_index(1, [2, row + 1])];
        assert!((beside - (1.0 - 0.5 * 0.37)).abs() < 1e-12, "{beside}");
    }
}
