//! The staggered (MAC) grid: cell-centred scalars, face-centred velocity
//! components, generic over the dimension `D`.
//!
//! Cells are numbered with axis 0 fastest. The faces normal to axis `a` form a
//! grid of `n + e_a` points; face `c` of axis `a` lies between cells
//! `c - e_a` and `c`.

use nalgebra::SVector;

/// A point or vector in `D` dimensions.
pub type Vector<const D: usize> = SVector<f64, D>;

/// Geometry and numbering of a uniform MAC grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid<const D: usize> {
    /// Cells per axis.
    pub n: [usize; D],
    /// Cell size (square or cubic cells).
    pub dx: f64,
    /// Position of the lower corner of cell 0.
    pub origin: Vector<D>,
    cell_stride: [usize; D],
    face_stride: [[usize; D]; D],
    face_dims: [[usize; D]; D],
}

impl<const D: usize> Grid<D> {
    /// A grid of `n` cells of size `dx` whose lower corner is `origin`.
    pub fn new(n: [usize; D], dx: f64, origin: Vector<D>) -> Self {
        assert!(n.iter().all(|&k| k >= 2), "a grid needs at least 2 cells per axis");
        let strides = |dims: &[usize; D]| {
            let mut s = [0usize; D];
            let mut acc = 1;
            for a in 0..D {
                s[a] = acc;
                acc *= dims[a];
            }
            s
        };
        let face_dims: [[usize; D]; D] = std::array::from_fn(|a| {
            let mut m = n;
            m[a] += 1;
            m
        });
        Grid { n, dx, origin, cell_stride: strides(&n), face_stride: std::array::from_fn(|a| strides(&face_dims[a])), face_dims }
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.n.iter().product()
    }

    /// Number of faces normal to axis `a`.
    pub fn num_faces(&self, a: usize) -> usize {
        self.face_dims[a].iter().product()
    }

    /// Dimensions of the face grid of axis `a` (`n + e_a`).
    pub fn face_dims(&self, a: usize) -> [usize; D] {
        self.face_dims[a]
    }

    /// Linear index of stride one step along `a` in the cell numbering.
    pub fn cell_stride(&self, a: usize) -> usize {
        self.cell_stride[a]
    }

    /// Linear index step along axis `b` in the face grid of axis `a`.
    pub fn face_stride(&self, a: usize, b: usize) -> usize {
        self.face_stride[a][b]
    }

    /// Linear index of a cell.
    #[inline]
    pub fn cell_index(&self, c: [usize; D]) -> usize {
        (0..D).map(|a| c[a] * self.cell_stride[a]).sum()
    }

    /// Integer coordinates of cell `i`.
    #[inline]
    pub fn cell_coords(&self, i: usize) -> [usize; D] {
        unravel(self.n, i)
    }

    /// Linear index of face `c` normal to axis `a`.
    #[inline]
    pub fn face_index(&self, a: usize, c: [usize; D]) -> usize {
        (0..D).map(|b| c[b] * self.face_stride[a][b]).sum()
    }

    /// Integer coordinates of face `f` normal to axis `a`.
    #[inline]
    pub fn face_coords(&self, a: usize, f: usize) -> [usize; D] {
        unravel(self.face_dims[a], f)
    }

    /// The cells that share a face with cell `i`, axis by axis, the lower
    /// before the upper, each with that face.
    pub fn face_neighbours(&self, i: usize) -> impl Iterator<Item = FaceNeighbour> + '_ {
        let c = self.cell_coords(i);
        (0..D).flat_map(move |axis| {
            let s = self.cell_stride[axis];
            let mut up = c;
            up[axis] += 1;
            let lower = (c[axis] > 0).then(|| FaceNeighbour { cell: i - s, axis, face: self.face_index(axis, c) });
            let upper = (c[axis] + 1 < self.n[axis]).then(|| FaceNeighbour { cell: i + s, axis, face: self.face_index(axis, up) });
            lower.into_iter().chain(upper)
        })
    }

    /// Visit the faces of axis `a` that lie on the tank's two walls normal to `a`.
    pub fn for_each_wall_face(&self, a: usize, mut visit: impl FnMut(usize)) {
        let dims = self.face_dims[a];
        let stride = self.face_stride[a][a];
        let layers = self.num_faces(a) / (stride * dims[a]);
        for k in [0, dims[a] - 1] {
            for high in 0..layers {
                let base = high * stride * dims[a] + k * stride;
                for low in 0..stride {
                    visit(base + low);
                }
            }
        }
    }

    /// Centre of cell `c`.
    #[inline]
    pub fn cell_center(&self, c: [usize; D]) -> Vector<D> {
        Vector::<D>::from_fn(|b, _| self.origin[b] + (c[b] as f64 + 0.5) * self.dx)
    }

    /// Centre of face `c` normal to axis `a`.
    #[inline]
    pub fn face_center(&self, a: usize, c: [usize; D]) -> Vector<D> {
        Vector::<D>::from_fn(|b, _| {
            let shift = if b == a { 0.0 } else { 0.5 };
            self.origin[b] + (c[b] as f64 + shift) * self.dx
        })
    }

    /// Cell containing point `x`, clamped into the grid.
    #[inline]
    pub fn cell_of(&self, x: &Vector<D>) -> [usize; D] {
        std::array::from_fn(|b| floor_index((x[b] - self.origin[b]) / self.dx).min(self.n[b] - 1))
    }

    /// Upper corner of the grid.
    pub fn upper(&self) -> Vector<D> {
        Vector::<D>::from_fn(|b, _| self.origin[b] + self.n[b] as f64 * self.dx)
    }

    /// Stencil for multilinear interpolation of the face field of axis `a`
    /// (or of cell centres when `a == D`) at `x`: lower corner and fractions.
    #[inline]
    pub fn stencil(&self, a: usize, x: &Vector<D>) -> ([usize; D], [f64; D]) {
        let dims = if a < D { self.face_dims[a] } else { self.n };
        let mut lo = [0; D];
        let mut t = [0.0; D];
        for b in 0..D {
            let shift = if b == a { 0.0 } else { 0.5 };
            let g = (x[b] - self.origin[b]) / self.dx - shift;
            let max_lo = dims[b].saturating_sub(2);
            let i = floor_index(g).min(max_lo);
            lo[b] = i;
            t[b] = (g - i as f64).clamp(0.0, 1.0);
        }
        (lo, t)
    }
}

/// `g.floor().max(0.0) as usize` for every f64 (NaN: 0; beyond usize: usize::MAX):
/// the cast truncates toward zero, which is the floor for g >= 0, and saturates
/// at 0 below. Without SSE4.1 `f64::floor` is a libm call, which the transfers
/// made for every particle at every stencil (BENCHMARKS "Cell indices without floor").
#[inline]
pub fn floor_index(g: f64) -> usize {
    g as usize
}

/// Integer coordinates of linear index `i` in a box of `dims` (axis 0 fastest).
#[inline]
pub fn unravel<const D: usize>(dims: [usize; D], mut i: usize) -> [usize; D] {
    let mut c = [0; D];
    for k in 0..D {
        c[k] = i % dims[k];
        i /= dims[k];
    }
    c
}

/// Linear index of coordinates `c` in a box of `dims` (axis 0 fastest).
#[inline]
pub fn ravel<const D: usize>(dims: [usize; D], c: [usize; D]) -> usize {
    (0..D).rev().fold(0, |i, k| i * dims[k] + c[k])
}

/// A cell across a face from another ([`Grid::face_neighbours`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceNeighbour {
    /// The neighbour's index.
    pub cell: usize,
    /// The axis normal to the face they share.
    pub axis: usize,
    /// That face's index among the faces of `axis`.
    pub face: usize,
}

/// A velocity field on the faces of a MAC grid: one array per axis.
#[derive(Clone, Debug)]
pub struct FaceField<const D: usize> {
    /// `comp[a][f]`: the `a` component on face `f` normal to `a`.
    pub comp: [Vec<f64>; D],
}

impl<const D: usize> FaceField<D> {
    /// A field of zeros on `grid`.
    pub fn zeros(grid: &Grid<D>) -> Self {
        FaceField { comp: std::array::from_fn(|a| vec![0.0; grid.num_faces(a)]) }
    }

    /// Multilinear interpolation of the velocity at `x`.
    pub fn interpolate(&self, grid: &Grid<D>, x: &Vector<D>) -> Vector<D> {
        Vector::<D>::from_fn(|a, _| interpolate_component(grid, a, &self.comp[a], x))
    }

    /// Open fractions of a closed tank: 1 on interior faces, 0 on the walls.
    pub fn open_tank(grid: &Grid<D>) -> Self {
        let mut open = FaceField::zeros(grid);
        for a in 0..D {
            for (f, w) in open.comp[a].iter_mut().enumerate() {
                let c = grid.face_coords(a, f);
                *w = if c[a] == 0 || c[a] == grid.n[a] { 0.0 } else { 1.0 };
            }
        }
        open
    }

    /// Set the normal component on the tank's walls to zero (free slip).
    pub fn enforce_walls(&mut self, grid: &Grid<D>) {
        for a in 0..D {
            let u = &mut self.comp[a];
            grid.for_each_wall_face(a, |f| u[f] = 0.0);
        }
    }

    /// Largest magnitude of any face component.
    pub fn max_abs(&self) -> f64 {
        self.comp.iter().flat_map(|c| c.iter()).fold(0.0f64, |m, v| m.max(v.abs()))
    }
}

/// The `2^D` nodes and weights of multilinear interpolation at a point, on
/// the face grid of one axis or on the cell centres.
#[derive(Clone, Copy, Debug)]
pub struct Stencil {
    /// Linear index of each node (first `2^D` entries).
    pub index: [usize; 8],
    /// Weight of each node; they sum to one.
    pub weight: [f64; 8],
}

impl Stencil {
    /// Interpolate `field` with this stencil.
    #[inline]
    pub fn apply<const D: usize>(&self, field: &[f64]) -> f64 {
        let mut sum = 0.0;
        for k in 0..(1 << D) {
            sum += self.weight[k] * field[self.index[k]];
        }
        sum
    }
}

impl<const D: usize> Grid<D> {
    /// Interpolation stencil at `x` for face component `a` (`a == D`: cell
    /// centres). Outside the node range the nearest value is held.
    #[inline]
    pub fn interpolation_stencil(&self, a: usize, x: &Vector<D>) -> Stencil {
        let (lo, t) = self.stencil(a, x);
        let mut st = Stencil { index: [0; 8], weight: [0.0; 8] };
        st.index[0] = (0..D).map(|b| lo[b] * if a < D { self.face_stride[a][b] } else { self.cell_stride[b] }).sum();
        st.weight[0] = 1.0;
        let mut count = 1;
        for b in 0..D {
            let stride = if a < D { self.face_stride[a][b] } else { self.cell_stride[b] };
            for k in 0..count {
                st.index[k + count] = st.index[k] + stride;
                st.weight[k + count] = st.weight[k] * t[b];
                st.weight[k] *= 1.0 - t[b];
            }
            count *= 2;
        }
        st
    }
}

/// Multilinear interpolation of one face component (`a < D`) or of a
/// cell-centred field (`a == D`) at `x`.
#[inline]
pub fn interpolate_component<const D: usize>(grid: &Grid<D>, a: usize, field: &[f64], x: &Vector<D>) -> f64 {
    grid.interpolation_stencil(a, x).apply::<D>(field)
}

/// Sum of `f(i)` for `i` in `0..n`, added up in fixed chunks so the result is
/// bit-identical whatever the number of threads.
pub fn deterministic_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    use rayon::prelude::*;
    let partial: Vec<f64> = (0..n.div_ceil(SUM_CHUNK)).into_par_iter().map(|k| (k * SUM_CHUNK..((k + 1) * SUM_CHUNK).min(n)).map(&f).sum()).collect();
    partial.iter().sum()
}

/// The chunk of [`deterministic_sum`].
const SUM_CHUNK: usize = 4096;

/// The two sums of the pairs `f(i)` for `i` in `0..n`, where `f` is
/// `(0.0, 0.0)`, positive zeros, at every index but those of `at`
/// (ascending): each is [`deterministic_sum`] of its half, to the bit (the
/// same chunks and order), asking `f` at `at` alone. Adding `+0.0` to a sum
/// leaves it as it is unless it is `-0.0`, which it makes `+0.0`; and a sum
/// with a nonzero term or a `+0.0` one is never `-0.0`. So each chunk folds
/// its indices of `at` in order, then adds one `+0.0` if it skipped any.
pub fn deterministic_sum_pair_at(n: usize, at: &[usize], f: impl Fn(usize) -> (f64, f64)) -> (f64, f64) {
    debug_assert!(at.windows(2).all(|w| w[0] < w[1]) && at.last().is_none_or(|&i| i < n));
    // What `Iterator::sum` folds from (a signed zero): each chunk folds as it does.
    let zero: f64 = std::iter::empty::<f64>().sum();
    let chunks = n.div_ceil(SUM_CHUNK);
    let mut partial = vec![(zero, zero); chunks];
    let mut asked = vec![0usize; chunks];
    for &i in at {
        let k = i / SUM_CHUNK;
        let (x, y) = f(i);
        partial[k] = (partial[k].0 + x, partial[k].1 + y);
        asked[k] += 1;
    }
    for (k, p) in partial.iter_mut().enumerate() {
        if asked[k] < ((k + 1) * SUM_CHUNK).min(n) - k * SUM_CHUNK {
            *p = (p.0 + 0.0, p.1 + 0.0);
        }
    }
    (partial.iter().map(|p| p.0).sum(), partial.iter().map(|p| p.1).sum())
}

impl<const D: usize> crate::checkpoint::State for FaceField<D> {
    fn save(&self, e: &mut crate::checkpoint::Encoder) {
        self.comp.iter().for_each(|c| e.f64s(c));
    }

    fn load(&mut self, d: &mut crate::checkpoint::Decoder<'_>) -> Result<(), crate::checkpoint::CheckpointError> {
        for (a, c) in self.comp.iter_mut().enumerate() {
            d.f64s_into(&format!("face field, axis {a}"), c)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cast is the floor it replaces, at the edges too.
    #[test]
    fn floor_index_is_the_clamped_floor() {
        let edges = [
            -1e300,
            -2.5,
            -1.0,
            -0.999_999,
            -1e-300,
            -0.0,
            0.0,
            1e-300,
            0.5,
            0.999_999_999_999_999_9,
            1.0,
            2.0 - f64::EPSILON,
            2.0,
            12345.678,
            2f64.powi(53),
            1e300,
        ];
        for g in edges.into_iter().chain([f64::NAN, f64::INFINITY, f64::NEG_INFINITY]).chain((0..2000).map(|k| (k as f64 - 1000.0) * 0.0137)) {
            assert_eq!(floor_index(g), g.floor().max(0.0) as usize, "{g}");
        }
    }

    #[test]
    fn numbering_round_trips() {
        let g = Grid::<3>::new([4, 3, 5], 0.1, Vector::<3>::zeros());
        for i in 0..g.num_cells() {
            assert_eq!(g.cell_index(g.cell_coords(i)), i);
        }
        for a in 0..3 {
            for f in 0..g.num_faces(a) {
                assert_eq!(g.face_index(a, g.face_coords(a, f)), f);
            }
        }
        assert_eq!(g.num_faces(0), 5 * 3 * 5);
    }

    #[test]
    fn face_neighbours_share_the_face_between_them() {
        let g = Grid::<3>::new([4, 3, 5], 0.1, Vector::<3>::zeros());
        let mut interior_faces = 0;
        for i in 0..g.num_cells() {
            let c = g.cell_coords(i);
            for n in g.face_neighbours(i) {
                let d = g.cell_coords(n.cell);
                // The two cells differ by one along the face's axis, and the face lies between them.
                assert_eq!((0..3).map(|b| c[b].abs_diff(d[b])).sum::<usize>(), 1);
                assert_eq!(c[n.axis].abs_diff(d[n.axis]), 1);
                let mut upper = c;
                upper[n.axis] = c[n.axis].max(d[n.axis]);
                assert_eq!(n.face, g.face_index(n.axis, upper));
                interior_faces += 1;
            }
        }
        // Each face between two cells is seen from both sides.
        let between: usize = (0..3).map(|a| g.num_faces(a) - 2 * g.num_faces(a) / g.face_dims(a)[a]).sum();
        assert_eq!(interior_faces, 2 * between);
        let corner: Vec<usize> = g.face_neighbours(0).map(|n| n.cell).collect();
        assert_eq!(corner, vec![1, 4, 12]);
    }

    #[test]
    fn wall_faces_are_the_boundary_faces() {
        let g = Grid::<3>::new([4, 3, 5], 0.1, Vector::<3>::zeros());
        for a in 0..3 {
            let mut seen = Vec::new();
            g.for_each_wall_face(a, |f| seen.push(f));
            seen.sort();
            let expect: Vec<usize> = (0..g.num_faces(a))
                .filter(|&f| {
                    let c = g.face_coords(a, f);
                    c[a] == 0 || c[a] == g.n[a]
                })
                .collect();
            assert_eq!(seen, expect);
        }
    }

    #[test]
    fn interpolation_reproduces_linear_fields() {
        let g = Grid::<2>::new([6, 5], 0.2, Vector::<2>::new(-0.3, 0.1));
        let mut u = FaceField::zeros(&g);
        for a in 0..2 {
            for f in 0..g.num_faces(a) {
                let x = g.face_center(a, g.face_coords(a, f));
                u.comp[a][f] = 1.0 + 2.0 * x[0] - 3.0 * x[1] + a as f64;
            }
        }
        let x = Vector::<2>::new(0.37, 0.55);
        let v = u.interpolate(&g, &x);
        for a in 0..2 {
            let exact = 1.0 + 2.0 * x[0] - 3.0 * x[1] + a as f64;
            assert!((v[a] - exact).abs() < 1e-12);
        }
    }

    #[test]
    fn deterministic_sum_matches_serial() {
        let s = deterministic_sum(10_001, |i| i as f64);
        assert_eq!(s, 10_000.0 * 10_001.0 / 2.0);
    }

    /// Asked only where the terms may be nonzero, each half of the pair sum is
    /// [`deterministic_sum`] of that half over every index, to the bit: terms
    /// whose sum depends on the order, signed zeros and cancelling terms at
    /// the indices asked; chunks asked at no index, at some and at every one.
    #[test]
    fn the_pair_sum_asked_where_it_may_be_nonzero_is_each_half_s_deterministic_sum_to_the_bit() {
        let n = 3 * 4096 + 1000;
        let whole_chunk: Vec<usize> = (4096..8192).collect();
        let sets: [(&str, Vec<usize>); 6] = [
            ("none", vec![]),
            ("every index", (0..n).collect()),
            ("scattered", (0..n).filter(|i| i % 613 == 5).collect()),
            ("the second chunk whole", whole_chunk.clone()),
            ("the second chunk whole and the last part", whole_chunk.iter().copied().chain(3 * 4096..n).collect()),
            ("the first and last", vec![0, n - 1]),
        ];
        type Terms = fn(usize) -> (f64, f64);
        let terms: [(&str, Terms); 3] = [
            ("uneven", |i| (((i as f64 * 0.618_033_988_7).fract() - 0.5) * 10f64.powi((i % 23) as i32 - 11), (i % 7) as f64)),
            ("negative zeros", |_| (-0.0, -0.0)),
            ("cancelling", |i| if i % 2 == 0 { (1.5, -0.0) } else { (-1.5, 0.0) }),
        ];
        for (set, at) in &sets {
            for (name, f) in terms {
                let on = |i: usize| if at.binary_search(&i).is_ok() { f(i) } else { (0.0, 0.0) };
                let (a, b) = deterministic_sum_pair_at(n, at, f);
                let (wa, wb) = (deterministic_sum(n, |i| on(i).0), deterministic_sum(n, |i| on(i).1));
                assert_eq!((a.to_bits(), b.to_bits()), (wa.to_bits(), wb.to_bits()), "{name} at {set}: {a}, {b} against {wa}, {wb}");
            }
        }
    }
}
