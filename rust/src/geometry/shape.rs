//! Exact geometry of fixed solids and rigid bodies: signed distance, mass
//! properties and surface samples of boxes, balls, simple polygons (2D) and
//! closed triangle meshes (3D), and the cut-cell face fractions of Batty,
//! Bertails & Bridson (2007) from signed distances sampled at grid nodes.
//!
//! Polygons and meshes answer distance queries through a bounding volume
//! hierarchy; their sign comes from angle-weighted pseudo-normals (Bærentzen &
//! Aanæs 2005), exact for a closed, consistently oriented boundary.

use std::f64::consts::PI;
use std::path::Path;

use crate::grid::{unravel, Vector};
use nalgebra::{Matrix3, Vector2, Vector3};

use super::error::GeometryError;
use super::mesh::Mesh;
use super::polygon::Polygon;

/// Mass properties of a shape of unit density.
#[derive(Clone, Debug, PartialEq)]
pub struct MassProperties {
    /// Volume, m^3 (area in 2D, m^2).
    pub volume: f64,
    /// Centroid in the shape frame, `D` numbers.
    pub centroid: Vec<f64>,
    /// Inertia tensor about the centroid, `∫ (|r|² I - r rᵀ) dV`. In 2D only
    /// entry (2, 2) is set: the polar moment `∫ |r|² dA` about the axis
    /// normal to the x-z plane.
    pub inertia: Matrix3<f64>,
}

/// A shape in its own frame: a box, a ball (2D and 3D), a simple polygon
/// (2D) or a closed triangle mesh (3D).
#[derive(Clone, Debug)]
pub struct Shape<const D: usize> {
    kind: Kind<D>,
    /// The geometry is stored about its own origin and placed at `offset`.
    offset: Vector<D>,
}

#[derive(Clone, Debug)]
enum Kind<const D: usize> {
    Cuboid { half: Vector<D> },
    Ball { radius: f64 },
    Polygon(Box<Polygon>),
    Mesh(Box<Mesh>),
}

impl<const D: usize> Shape<D> {
    /// A box of the given half extents centred on the origin (positive half extents).
    pub fn cuboid(half_extents: Vector<D>) -> Self {
        Shape { kind: Kind::Cuboid { half: half_extents }, offset: Vector::<D>::zeros() }
    }

    /// A circle (2D) or sphere (3D) of positive `radius` centred on the origin.
    pub fn ball(radius: f64) -> Self {
        Shape { kind: Kind::Ball { radius }, offset: Vector::<D>::zeros() }
    }

    /// A simple polygon (2D only) with at least 3 vertices `[x, z]` in either
    /// orientation (stored counter-clockwise) and nonzero area. Repeated
    /// consecutive vertices, a closing copy of the first included, are dropped.
    pub fn polygon(vertices: Vec<[f64; 2]>) -> Result<Self, GeometryError> {
        Self::polygon_named(vertices, "polygon")
    }

    pub(crate) fn polygon_named(vertices: Vec<[f64; 2]>, what: &str) -> Result<Self, GeometryError> {
        if D != 2 {
            return Err(GeometryError::WrongDimension { what: what.to_string(), expected: 2, got: D });
        }
        let p = Polygon::checked(vertices, what)?;
        Ok(Shape { kind: Kind::Polygon(Box::new(p)), offset: Vector::<D>::zeros() })
    }

    /// A closed triangle mesh (3D only) read from an ASCII or binary STL file.
    /// Duplicate vertices are merged; the mesh must be closed (every edge in
    /// exactly two triangles) and orientable; triangles are turned to face
    /// outward.
    pub fn mesh_from_stl(path: &Path) -> Result<Self, GeometryError> {
        let what = path.display().to_string();
        if D != 3 {
            return Err(GeometryError::WrongDimension { what, expected: 3, got: D });
        }
        let stl = read_stl(path)?;
        let vertices = stl.vertices.iter().map(|v| v.0.map(f64::from)).collect();
        let triangles = stl.faces.iter().map(|f| f.vertices).collect();
        let m = Mesh::checked(vertices, triangles, &what)?;
        Ok(Shape { kind: Kind::Mesh(Box::new(m)), offset: Vector::<D>::zeros() })
    }

    /// A closed triangle mesh (3D only) from vertices and triangles (indices
    /// into `vertices`), checked and oriented as in [`Shape::mesh_from_stl`].
    pub fn mesh(vertices: Vec<[f64; 3]>, triangles: Vec<[usize; 3]>) -> Result<Self, GeometryError> {
        if D != 3 {
            return Err(GeometryError::WrongDimension { what: "mesh".into(), expected: 3, got: D });
        }
        let m = Mesh::checked(vertices, triangles, "mesh")?;
        Ok(Shape { kind: Kind::Mesh(Box::new(m)), offset: Vector::<D>::zeros() })
    }

    /// The same shape moved by `t`.
    pub fn translated(&self, t: Vector<D>) -> Self {
        Shape { kind: self.kind.clone(), offset: self.offset + t }
    }

    /// `"box"`, `"ball"`, `"polygon"` or `"mesh"`.
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            Kind::Cuboid { .. } => "box",
            Kind::Ball { .. } => "ball",
            Kind::Polygon(_) => "polygon",
            Kind::Mesh(_) => "mesh",
        }
    }

    /// Signed distance to the boundary, negative inside; exact for every kind.
    pub fn signed_distance(&self, x: &Vector<D>) -> f64 {
        let y = x - self.offset;
        match &self.kind {
            Kind::Cuboid { half } => {
                let q = y.abs() - half;
                let outside = q.map(|v| v.max(0.0)).norm();
                outside + q.max().min(0.0)
            }
            Kind::Ball { radius } => y.norm() - radius,
            Kind::Polygon(p) => p.signed_distance(&Vector2::new(y[0], y[1])),
            Kind::Mesh(m) => m.signed_distance(&Vector3::new(y[0], y[1], y[2])),
        }
    }

    /// Axis-aligned bounding box (lower, upper) in the shape frame.
    pub fn aabb(&self) -> (Vector<D>, Vector<D>) {
        let (lo, hi) = match &self.kind {
            Kind::Cuboid { half } => (-half, *half),
            Kind::Ball { radius } => (Vector::<D>::repeat(-radius), Vector::<D>::repeat(*radius)),
            Kind::Polygon(p) => (Vector::<D>::from_fn(|b, _| p.lo[b]), Vector::<D>::from_fn(|b, _| p.hi[b])),
            Kind::Mesh(m) => (Vector::<D>::from_fn(|b, _| m.lo[b]), Vector::<D>::from_fn(|b, _| m.hi[b])),
        };
        (lo + self.offset, hi + self.offset)
    }

    /// Exact volume (area), centroid and inertia about the centroid for unit
    /// density; polygons by Green's theorem, meshes by the divergence theorem
    /// over signed tetrahedra (Eberly, "Polyhedral mass properties").
    pub fn mass_properties(&self) -> MassProperties {
        let mut inertia = Matrix3::zeros();
        let (volume, centroid) = match &self.kind {
            Kind::Cuboid { half } => {
                let s = half * 2.0;
                let v = s.product();
                if D == 2 {
                    inertia[(2, 2)] = v * (s[0] * s[0] + s[1] * s[1]) / 12.0;
                } else {
                    for a in 0..3 {
                        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                        inertia[(a, a)] = v * (s[b] * s[b] + s[c] * s[c]) / 12.0;
                    }
                }
                (v, Vector::<D>::zeros())
            }
            Kind::Ball { radius: r } => {
                if D == 2 {
                    let v = PI * r * r;
                    inertia[(2, 2)] = 0.5 * v * r * r;
                    (v, Vector::<D>::zeros())
                } else {
                    let v = 4.0 / 3.0 * PI * r * r * r;
                    inertia = Matrix3::identity() * (0.4 * v * r * r);
                    (v, Vector::<D>::zeros())
                }
            }
            Kind::Polygon(p) => {
                let (a, c, j) = p.mass_properties();
                inertia[(2, 2)] = j;
                (a, Vector::<D>::from_fn(|b, _| c[b]))
            }
            Kind::Mesh(m) => {
                let (v, c, i) = m.mass_properties();
                inertia = i;
                (v, Vector::<D>::from_fn(|b, _| c[b]))
            }
        };
        let centroid = centroid + self.offset;
        MassProperties { volume, centroid: centroid.iter().copied().collect(), inertia }
    }

    /// The same shape translated so that its centroid is at the origin, and
    /// the centroid it had.
    pub fn centred(&self) -> (Self, Vector<D>) {
        let c = Vector::<D>::from_column_slice(&self.mass_properties().centroid);
        let local = c - self.offset;
        let kind = match &self.kind {
            Kind::Polygon(p) => Kind::Polygon(Box::new(p.translated(&Vector2::new(-local[0], -local[1])))),
            Kind::Mesh(m) => Kind::Mesh(Box::new(m.translated(&Vector3::new(-local[0], -local[1], -local[2])))),
            k => k.clone(),
        };
        (Shape { kind, offset: Vector::<D>::zeros() }, c)
    }

    /// Points on the boundary no further apart than `spacing`, for contact
    /// detection: a box's edges (2D) or faces (3D) on a lattice, Fibonacci
    /// points on a sphere, a polygon's edges with its vertices, a mesh's
    /// vertices, edges and triangle interiors. A spacing that is not positive
    /// and finite gives the coarsest sampling (corners, vertices).
    pub fn surface_points(&self, spacing: f64) -> Vec<Vector<D>> {
        let s = if spacing.is_finite() && spacing > 0.0 { spacing } else { f64::INFINITY };
        let pieces = |len: f64| ((len / s).ceil() as usize).max(1);
        let mut out = Vec::new();
        match &self.kind {
            Kind::Cuboid { half } => {
                let n: [usize; D] = std::array::from_fn(|b| pieces(2.0 * half[b]));
                let lower_dims: [usize; D] = std::array::from_fn(|b| if b + 1 < D { n[b] + 1 } else { 1 });
                let layers: usize = lower_dims.iter().product();
                let last = n[D - 1];
                for l in 0..layers {
                    let m = unravel(lower_dims, l);
                    let on_side = (0..D - 1).any(|b| m[b] == 0 || m[b] == n[b]);
                    let ks: Vec<usize> = if on_side { (0..=last).collect() } else { vec![0, last] };
                    for k in ks {
                        out.push(Vector::<D>::from_fn(|b, _| {
                            let i = if b + 1 < D { m[b] } else { k };
                            -half[b] + 2.0 * half[b] * i as f64 / n[b] as f64
                        }));
                    }
                }
            }
            Kind::Ball { radius: r } => {
                if D == 2 {
                    let n = pieces(2.0 * PI * r).max(8);
                    for k in 0..n {
                        let t = 2.0 * PI * k as f64 / n as f64;
                        out.push(Vector::<D>::from_fn(|b, _| r * if b == 0 { t.cos() } else { t.sin() }));
                    }
                } else {
                    // Half a spacing squared per point keeps neighbours about 0.76 spacing apart.
                    let n = ((8.0 * PI * r * r / (s * s)).ceil() as usize).max(12);
                    let golden = PI * (3.0 - 5f64.sqrt());
                    for k in 0..n {
                        let z = 1.0 - (2 * k + 1) as f64 / n as f64;
                        let rho = (1.0 - z * z).max(0.0).sqrt();
                        let t = golden * k as f64;
                        let p = [rho * t.cos(), rho * t.sin(), z];
                        out.push(Vector::<D>::from_fn(|b, _| r * p[b]));
                    }
                }
            }
            Kind::Polygon(p) => {
                let n = p.v.len();
                for i in 0..n {
                    let (a, b) = (p.v[i], p.v[(i + 1) % n]);
                    let m = pieces((b - a).norm());
                    for k in 0..m {
                        let q = a + (b - a) * (k as f64 / m as f64);
                        out.push(Vector::<D>::from_fn(|c, _| q[c]));
                    }
                }
            }
            Kind::Mesh(mesh) => {
                let put = |out: &mut Vec<Vector<D>>, q: Vector3<f64>| out.push(Vector::<D>::from_fn(|c, _| q[c]));
                for &q in &mesh.v {
                    put(&mut out, q);
                }
                for t in &mesh.t {
                    let [a, b, c] = t.map(|i| mesh.v[i]);
                    for k in 0..3 {
                        // Oriented consistently, each edge runs low to high index exactly once.
                        let (i, j) = (t[k], t[(k + 1) % 3]);
                        if i < j {
                            let (p, q) = (mesh.v[i], mesh.v[j]);
                            let m = pieces((q - p).norm());
                            for l in 1..m {
                                put(&mut out, p + (q - p) * (l as f64 / m as f64));
                            }
                        }
                    }
                    // A lattice along the two shorter edges: slivers get few points.
                    let p = [a, b, c];
                    let len = |k: usize| (p[(k + 1) % 3] - p[k]).norm_squared();
                    let long = if len(0) >= len(1) && len(0) >= len(2) {
                        0
                    } else if len(1) >= len(2) {
                        1
                    } else {
                        2
                    };
                    let k = (long + 2) % 3;
                    let (o, e, f) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
                    let (m1, m2) = (pieces((e - o).norm()), pieces((f - o).norm()));
                    for i in 1..m1 {
                        for j in (1..m2).take_while(|j| i * m2 + j * m1 < m1 * m2) {
                            put(&mut out, o + (e - o) * (i as f64 / m1 as f64) + (f - o) * (j as f64 / m2 as f64));
                        }
                    }
                }
            }
        }
        for p in &mut out {
            *p += self.offset;
        }
        out
    }

    /// The boundary for drawing, in the shape frame: in 2D a closed polygon
    /// (vertices counter-clockwise, no triangles); in 3D vertices and outward
    /// triangles. A ball is a `segments`-gon (2D) or a latitude-longitude
    /// sphere of `segments` meridians (3D); `segments` is raised to 8.
    pub fn outline(&self, segments: usize) -> (Vec<Vector<D>>, Vec<[usize; 3]>) {
        let n = segments.max(8);
        let at = |p: [f64; 3]| Vector::<D>::from_fn(|b, _| p[b]);
        let (mut v, t): (Vec<Vector<D>>, Vec<[usize; 3]>) = match &self.kind {
            Kind::Cuboid { half } if D == 2 => {
                let (hx, hz) = (half[0], half[1]);
                (vec![at([-hx, -hz, 0.0]), at([hx, -hz, 0.0]), at([hx, hz, 0.0]), at([-hx, hz, 0.0])], Vec::new())
            }
            Kind::Cuboid { half } => {
                let v = (0..8).map(|k| Vector::<D>::from_fn(|b, _| if (k >> b) & 1 == 1 { half[b] } else { -half[b] })).collect();
                // Corner k has bit b set on the + side of axis b; each face as two outward triangles.
                let t =
                    vec![[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]];
                (v, t)
            }
            Kind::Ball { radius: r } if D == 2 => {
                let v = (0..n)
                    .map(|k| {
                        let a = 2.0 * PI * k as f64 / n as f64;
                        at([r * a.cos(), r * a.sin(), 0.0])
                    })
                    .collect();
                (v, Vec::new())
            }
            Kind::Ball { radius: r } => {
                let rings = n / 2;
                let mut v = vec![at([0.0, 0.0, -r])];
                for i in 1..rings {
                    let polar = PI * i as f64 / rings as f64;
                    for k in 0..n {
                        let a = 2.0 * PI * k as f64 / n as f64;
                        v.push(at([r * polar.sin() * a.cos(), r * polar.sin() * a.sin(), -r * polar.cos()]));
                    }
                }
                v.push(at([0.0, 0.0, *r]));
                let top = v.len() - 1;
                let ring = |i: usize, k: usize| 1 + (i - 1) * n + k % n;
                let mut t = Vec::new();
                for k in 0..n {
                    t.push([0, ring(1, k + 1), ring(1, k)]);
                    t.push([top, ring(rings - 1, k), ring(rings - 1, k + 1)]);
                }
                for i in 1..rings - 1 {
                    for k in 0..n {
                        t.push([ring(i, k), ring(i, k + 1), ring(i + 1, k + 1)]);
                        t.push([ring(i, k), ring(i + 1, k + 1), ring(i + 1, k)]);
                    }
                }
                (v, t)
            }
            Kind::Polygon(p) => (p.v.iter().map(|q| at([q.x, q.y, 0.0])).collect(), Vec::new()),
            Kind::Mesh(m) => (m.v.iter().map(|q| at([q.x, q.y, q.z])).collect(), m.t.clone()),
        };
        for p in &mut v {
            *p += self.offset;
        }
        (v, t)
    }

    /// Generalized winding number (Jacobson et al. 2013) at `x`: 1 inside, 0
    /// outside a closed mesh; for other kinds 1 inside and 0 outside by the
    /// signed distance. Slow (all triangles): for checks, not inner loops.
    pub fn winding_number(&self, x: &Vector<D>) -> f64 {
        match &self.kind {
            Kind::Mesh(m) => {
                let y = x - self.offset;
                m.winding_number(&Vector3::new(y[0], y[1], y[2]))
            }
            _ => {
                if self.signed_distance(x) < 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// Read an STL with `stl_io`, working around two habits of real files: an
/// ASCII header `solid` with no name, and a binary header that starts with
/// `solid` (which `stl_io` would take for ASCII).
fn read_stl(path: &Path) -> Result<stl_io::IndexedMesh, GeometryError> {
    let err = |source| GeometryError::Read { path: path.to_path_buf(), source };
    let mut bytes = std::fs::read(path).map_err(err)?;
    if bytes.starts_with(b"solid") && bytes.get(5).is_some_and(|c| *c != b' ' && c.is_ascii_whitespace()) {
        bytes.insert(5, b' ');
    }
    let first = stl_io::read_stl(&mut std::io::Cursor::new(&bytes));
    match first {
        Ok(m) => Ok(m),
        Err(e) => {
            let count = bytes.get(80..84).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as usize);
            if bytes.starts_with(b"solid") && count.is_some_and(|n| bytes.len() == 84 + 50 * n) {
                bytes[..80].fill(0);
                stl_io::read_stl(&mut std::io::Cursor::new(&bytes)).map_err(err)
            } else {
                Err(err(e))
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use std::path::PathBuf;

    use super::super::mesh::xyz;
    use super::super::polygon::segment_parameter;
    use super::*;
    use crate::math::rng::uniform;

    const MISSILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/cases/missile.stl");
    const R: f64 = 0.05;
    const LENGTH: f64 = 0.20;
    const NOSE: f64 = 0.08;
    const SEGMENTS: usize = 32;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// A random point in the box [lo, hi].
    fn random_point<const D: usize>(lo: &Vector<D>, hi: &Vector<D>, seed: u64, i: u64) -> Vector<D> {
        Vector::<D>::from_fn(|b, _| lo[b] + (hi[b] - lo[b]) * uniform(seed, i, b as u64))
    }

    pub(crate) fn unit_cube() -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
        let v = (0..8).map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]).collect();
        // Two outward triangles per face; vertex i has bits (x, y, z).
        let t = vec![
            [0, 2, 3],
            [0, 3, 1], // z = 0
            [4, 5, 7],
            [4, 7, 6], // z = 1
            [0, 1, 5],
            [0, 5, 4], // y = 0
            [2, 6, 7],
            [2, 7, 3], // y = 1
            [0, 4, 6],
            [0, 6, 2], // x = 0
            [1, 3, 7],
            [1, 7, 5], // x = 1
        ];
        (v, t)
    }

    /// The missile of `cases/make_missile_stl.py`, in f64.
    fn missile_mesh() -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
        let n = SEGMENTS;
        let mut v = Vec::new();
        for z in [0.0, LENGTH] {
            for k in 0..n {
                let t = 2.0 * PI * k as f64 / n as f64;
                v.push([R * t.cos(), R * t.sin(), z]);
            }
        }
        v.push([0.0, 0.0, LENGTH]);
        v.push([0.0, 0.0, -NOSE]);
        let (c, a) = (2 * n, 2 * n + 1);
        let mut t = Vec::new();
        for b in 0..n {
            let nb = (b + 1) % n;
            t.push([b, nb, nb + n]);
            t.push([b, nb + n, b + n]);
            t.push([c, b + n, nb + n]);
            t.push([a, nb, b]);
        }
        (v, t)
    }

    /// Volume, centroid height, axial and transverse inertia about the
    /// centroid of a regular-32-gon prism with a pyramid nose.
    fn missile_analytic() -> (f64, f64, f64, f64) {
        let th = 2.0 * PI / SEGMENTS as f64;
        let n = SEGMENTS as f64;
        let area = 0.5 * n * R * R * th.sin();
        // Polar moment of the 32-gon about its centre: N triangles (O, P1, P2).
        let j = n * R.powi(4) * th.sin() * (2.0 + th.cos()) / 12.0;
        let (vp, vc) = (area * LENGTH, area * NOSE / 3.0);
        let v = vp + vc;
        let zc = (vp * LENGTH / 2.0 - vc * NOSE / 4.0) / v;
        let izz = j * (LENGTH + NOSE / 5.0);
        // Sections scale as (s / h) from the apex: ∫ J/2 (s/h)^4 ds, ∫ A (s/h)^2 (s - h)^2 ds.
        let ixx_origin = 0.5 * j * LENGTH + area * LENGTH.powi(3) / 3.0 + 0.1 * j * NOSE + area * NOSE.powi(3) / 30.0;
        (v, zc, izz, ixx_origin - v * zc * zc)
    }

    #[test]
    fn box_and_ball_mass_properties_are_analytic() {
        let b = Shape::<3>::cuboid(Vector::<3>::new(0.5, 1.0, 1.5)).translated(Vector::<3>::new(1.0, 2.0, 3.0));
        let m = b.mass_properties();
        assert!(close(m.volume, 6.0, 1e-14));
        assert_eq!(m.centroid, vec![1.0, 2.0, 3.0]);
        assert!(close(m.inertia[(0, 0)], 6.0 * (4.0 + 9.0) / 12.0, 1e-14));
        assert!(close(m.inertia[(1, 1)], 6.0 * (1.0 + 9.0) / 12.0, 1e-14));
        assert!(close(m.inertia[(2, 2)], 6.0 * (1.0 + 4.0) / 12.0, 1e-14));
        let b2 = Shape::<2>::cuboid(Vector::<2>::new(1.0, 0.5)).mass_properties();
        assert!(close(b2.volume, 2.0, 1e-15) && close(b2.inertia[(2, 2)], 2.0 * 5.0 / 12.0, 1e-15));
        assert_eq!(b2.inertia[(0, 0)], 0.0);
        let disc = Shape::<2>::ball(0.3).mass_properties();
        assert!(close(disc.volume, PI * 0.09, 1e-15) && close(disc.inertia[(2, 2)], PI * 0.3f64.powi(4) / 2.0, 1e-15));
        let sphere = Shape::<3>::ball(0.3).mass_properties();
        let v = 4.0 / 3.0 * PI * 0.027;
        assert!(close(sphere.volume, v, 1e-15));
        for a in 0..3 {
            assert!(close(sphere.inertia[(a, a)], 0.4 * v * 0.09, 1e-15));
        }
    }

    #[test]
    fn l_shaped_polygon_mass_properties_match_hand_values() {
        let l = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]];
        // Two 2 m² rectangles: centroids (1, 0.5) and (0.5, 2), each 10/12 about its own centroid.
        let j = 2.0 * (10.0 / 12.0 + 2.0 * (0.25f64.powi(2) + 0.75f64.powi(2)));
        for verts in [l.clone(), l.iter().rev().copied().collect()] {
            let m = Shape::<2>::polygon(verts).unwrap().translated(Vector::<2>::new(10.0, -5.0)).mass_properties();
            assert!(close(m.volume, 4.0, 1e-13), "{}", m.volume);
            assert!(close(m.centroid[0], 10.75, 1e-13) && close(m.centroid[1], -3.75, 1e-13), "{:?}", m.centroid);
            assert!(close(m.inertia[(2, 2)], j, 1e-13), "{} vs {j}", m.inertia[(2, 2)]);
            assert!(close(j, 25.0 / 6.0, 1e-15));
        }
    }

    #[test]
    fn unit_cube_mesh_mass_properties_and_orientation() {
        let (v, t) = unit_cube();
        let inward: Vec<[usize; 3]> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
        let mut one_flipped = t.clone();
        one_flipped[5].swap(0, 1);
        for tris in [t, inward, one_flipped] {
            let m = Shape::<3>::mesh(v.clone(), tris).unwrap().mass_properties();
            assert!(close(m.volume, 1.0, 1e-14));
            for a in 0..3 {
                assert!(close(m.centroid[a], 0.5, 1e-14));
                for b in 0..3 {
                    let expect = if a == b { 1.0 / 6.0 } else { 0.0 };
                    assert!(close(m.inertia[(a, b)], expect, 1e-14), "{}", m.inertia);
                }
            }
        }
    }

    #[test]
    fn missile_mass_properties_match_prism_and_pyramid() {
        let (v, zc, izz, ixx) = missile_analytic();
        let (verts, tris) = missile_mesh();
        let exact = Shape::<3>::mesh(verts, tris).unwrap().mass_properties();
        assert!(close(exact.volume, v, 1e-12 * v), "{} vs {v}", exact.volume);
        assert!(close(exact.centroid[2], zc, 1e-12) && exact.centroid[0].abs() < 1e-15 && exact.centroid[1].abs() < 1e-15);
        assert!(close(exact.inertia[(2, 2)], izz, 1e-12 * izz), "{} vs {izz}", exact.inertia[(2, 2)]);
        assert!(close(exact.inertia[(0, 0)], ixx, 1e-12 * ixx) && close(exact.inertia[(1, 1)], ixx, 1e-12 * ixx));
        // The STL stores f32: agreement to its rounding, 1e-9 in SI units.
        let stl = Shape::<3>::mesh_from_stl(Path::new(MISSILE)).unwrap().mass_properties();
        assert!(close(stl.volume, v, 1e-9) && close(stl.volume, v, 1e-6 * v), "{} vs {v}", stl.volume);
        assert!(close(stl.centroid[2], zc, 1e-8), "{} vs {zc}", stl.centroid[2]);
        assert!(close(stl.inertia[(2, 2)], izz, 1e-9) && close(stl.inertia[(2, 2)], izz, 1e-6 * izz));
        assert!(close(stl.inertia[(0, 0)], ixx, 1e-6 * ixx));
    }

    #[test]
    fn box_and_ball_signed_distance_at_known_points() {
        let b = Shape::<3>::cuboid(Vector::<3>::new(1.0, 2.0, 3.0)).translated(Vector::<3>::new(1.0, 0.0, 0.0));
        let cases = [
            ([1.0, 0.0, 0.0], -1.0),
            ([1.5, 1.9, 0.0], -0.1),
            ([3.0, 0.0, 0.0], 1.0),
            ([3.0, 3.0, 0.0], 2f64.sqrt()),
            ([3.0, 3.0, 4.0], 3f64.sqrt()),
            ([2.0, 2.0, 3.0], 0.0),
        ];
        for (x, d) in cases {
            let s = b.signed_distance(&Vector::<3>::from(x));
            assert!(close(s, d, 1e-14), "{x:?}: {s} vs {d}");
        }
        let b2 = Shape::<2>::cuboid(Vector::<2>::new(1.0, 0.5));
        assert!(close(b2.signed_distance(&Vector::<2>::new(2.0, 1.5)), 2f64.sqrt(), 1e-15));
        assert!(close(b2.signed_distance(&Vector::<2>::new(0.2, 0.0)), -0.5, 1e-15));
        let ball = Shape::<2>::ball(0.5).translated(Vector::<2>::new(1.0, 1.0));
        assert!(close(ball.signed_distance(&Vector::<2>::new(1.0, 1.0)), -0.5, 1e-15));
        assert!(close(ball.signed_distance(&Vector::<2>::new(4.0, 5.0)), 4.5, 1e-15));
        let (lo, hi) = ball.aabb();
        assert_eq!((lo, hi), (Vector::<2>::new(0.5, 0.5), Vector::<2>::new(1.5, 1.5)));
    }

    /// Brute force: distance to the nearest edge, sign by the crossing number.
    fn polygon_reference(v: &[[f64; 2]], p: &Vector2<f64>) -> f64 {
        let n = v.len();
        let mut d = f64::INFINITY;
        let mut inside = false;
        for i in 0..n {
            let (a, b) = (Vector2::from(v[i]), Vector2::from(v[(i + 1) % n]));
            d = d.min((p - (a + (b - a) * segment_parameter(p, &a, &b))).norm());
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y) {
                inside = !inside;
            }
        }
        if inside {
            -d
        } else {
            d
        }
    }

    #[test]
    fn polygon_signed_distance_at_known_and_random_points() {
        let l = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]];
        let s = Shape::<2>::polygon(l.iter().rev().copied().collect()).unwrap();
        let cases = [
            ([0.5, 0.5], -0.5),
            ([1.5, 1.5], 0.5),             // outside, in the notch
            ([0.9, 0.9], -0.02f64.sqrt()), // inside, nearest the reflex vertex
            ([0.9, 1.1], -0.1),
            ([-1.0, -1.0], 2f64.sqrt()),
            ([2.0, 1.0], 0.0),
            ([1.0, 2.0], 0.0),
            ([3.0, 0.5], 1.0),
        ];
        for (x, d) in cases {
            let got = s.signed_distance(&Vector::<2>::from(x));
            assert!(close(got, d, 1e-14), "{x:?}: {got} vs {d}");
        }
        let (lo, hi) = (Vector::<2>::new(-0.5, -0.5), Vector::<2>::new(2.5, 3.5));
        for i in 0..2000 {
            let p = random_point(&lo, &hi, 11, i);
            let (got, want) = (s.signed_distance(&p), polygon_reference(&l, &Vector2::new(p[0], p[1])));
            assert!(close(got, want, 1e-13), "{p:?}: {got} vs {want}");
        }
        // A polygon with many edges exercises the BVH: a 200-gon star.
        let star: Vec<[f64; 2]> = (0..200)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / 200.0;
                let r = if k % 2 == 0 { 1.0 } else { 0.6 };
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        let s = Shape::<2>::polygon(star.clone()).unwrap();
        for i in 0..1000 {
            let p = random_point(&Vector::<2>::repeat(-1.2), &Vector::<2>::repeat(1.2), 12, i);
            let (got, want) = (s.signed_distance(&p), polygon_reference(&star, &Vector2::new(p[0], p[1])));
            assert!(close(got, want, 1e-13), "{p:?}: {got} vs {want}");
        }
    }

    #[test]
    fn cube_mesh_distance_equals_box_distance() {
        let (v, t) = unit_cube();
        let mesh = Shape::<3>::mesh(v, t).unwrap();
        let cube = Shape::<3>::cuboid(Vector::<3>::repeat(0.5)).translated(Vector::<3>::repeat(0.5));
        assert_eq!(mesh.aabb(), cube.aabb());
        for i in 0..3000 {
            let p = random_point(&Vector::<3>::repeat(-1.0), &Vector::<3>::repeat(2.0), 3, i);
            let (a, b) = (mesh.signed_distance(&p), cube.signed_distance(&p));
            assert!(close(a, b, 1e-14), "{p:?}: {a} vs {b}");
        }
        // Corners, edge midpoints and face centres pushed just off the surface, both ways.
        for c in 0..27 {
            let q = Vector::<3>::new((c % 3) as f64 * 0.5, ((c / 3) % 3) as f64 * 0.5, (c / 9) as f64 * 0.5);
            let out = (q - Vector::<3>::repeat(0.5)).normalize();
            if c == 13 {
                continue;
            }
            assert!(mesh.signed_distance(&(q + out * 1e-6)) > 0.0);
            assert!(mesh.signed_distance(&(q - out * 1e-6)) < 0.0);
        }
    }

    #[test]
    fn mesh_sign_agrees_with_winding_number() {
        let s = Shape::<3>::mesh_from_stl(Path::new(MISSILE)).unwrap();
        let (lo, hi) = s.aabb();
        let pad = Vector::<3>::repeat(0.02);
        let mut inside = 0;
        for i in 0..700 {
            let p = random_point(&(lo - pad), &(hi + pad), 5, i);
            let d = s.signed_distance(&p);
            let w = s.winding_number(&p);
            assert!(w.abs() < 1e-9 || (w - 1.0).abs() < 1e-9, "winding {w}");
            assert_eq!(d < 0.0, w > 0.5, "{p:?}: distance {d}, winding {w}");
            inside += (d < 0.0) as usize;
        }
        assert!(inside > 100, "{inside} points inside");
        // Points along the axis, through the apex and the cap centre.
        for k in 0..=60 {
            let p = Vector::<3>::new(0.0, 0.0, -0.1 + 0.005 * k as f64);
            let want = if p[2] < -NOSE - 1e-12 {
                -NOSE - p[2]
            } else if p[2] > LENGTH + 1e-12 {
                p[2] - LENGTH
            } else {
                f64::NAN
            };
            let d = s.signed_distance(&p);
            assert_eq!(d < 0.0, s.winding_number(&p) > 0.5);
            if want.is_finite() {
                assert!(close(d, want, 1e-7), "{p:?}: {d} vs {want}");
            }
        }
    }

    fn temp_path(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("picin-geometry-{}-{name}", std::process::id()))
    }

    #[test]
    fn ascii_and_binary_stl_give_the_same_shape() {
        let ascii = Shape::<3>::mesh_from_stl(Path::new(MISSILE)).unwrap();
        let Kind::Mesh(m) = &ascii.kind else { panic!("a mesh") };
        let triangles: Vec<stl_io::Triangle> =
            m.t.iter()
                .map(|t| stl_io::Triangle { normal: stl_io::Normal::new([0.0; 3]), vertices: t.map(|i| stl_io::Vertex::new(xyz(&m.v[i]).map(|x| x as f32))) })
                .collect();
        let mut bytes = Vec::new();
        stl_io::write_stl(&mut bytes, triangles.iter()).unwrap();
        let plain = temp_path("binary.stl");
        std::fs::write(&plain, &bytes).unwrap();
        // Some exporters start binary headers with "solid" too.
        bytes[..12].copy_from_slice(b"solid header");
        let tricky = temp_path("binary-solid.stl");
        std::fs::write(&tricky, &bytes).unwrap();
        for path in [&plain, &tricky] {
            let binary = Shape::<3>::mesh_from_stl(path).unwrap();
            let Kind::Mesh(b) = &binary.kind else { panic!("a mesh") };
            assert_eq!((&b.v, &b.t), (&m.v, &m.t));
            assert_eq!(binary.mass_properties(), ascii.mass_properties());
            std::fs::remove_file(path).unwrap();
        }
        // An ASCII header without a name.
        let text = std::fs::read_to_string(MISSILE).unwrap().replacen("solid missile", "solid", 1);
        let unnamed = temp_path("unnamed.stl");
        std::fs::write(&unnamed, text).unwrap();
        let again = Shape::<3>::mesh_from_stl(&unnamed).unwrap();
        std::fs::remove_file(&unnamed).unwrap();
        assert_eq!(again.mass_properties(), ascii.mass_properties());
    }

    #[test]
    fn bad_meshes_and_files_are_errors_that_name_them() {
        let (v, mut t) = unit_cube();
        t.pop();
        let e = Shape::<3>::mesh(v.clone(), t).unwrap_err();
        assert!(matches!(e, GeometryError::NotClosed { .. }), "{e}");
        let (_, mut t) = unit_cube();
        t.push([0, 2, 3]);
        assert!(matches!(Shape::<3>::mesh(v.clone(), t).unwrap_err(), GeometryError::NotClosed { .. }));
        let (_, mut t) = unit_cube();
        t[0][0] = 8;
        assert!(matches!(Shape::<3>::mesh(v.clone(), t).unwrap_err(), GeometryError::Invalid { .. }));
        let missing = Path::new("/nonexistent/dir/rocket.stl");
        let e = Shape::<3>::mesh_from_stl(missing).unwrap_err();
        assert!(matches!(e, GeometryError::Read { .. }) && e.to_string().contains("/nonexistent/dir/rocket.stl"), "{e}");
        let open = temp_path("open.stl");
        let text = std::fs::read_to_string(MISSILE).unwrap();
        let cut = text.find("  facet").unwrap();
        let end = text[cut..].find("endfacet").unwrap() + cut + "endfacet\n".len();
        std::fs::write(&open, format!("{}{}", &text[..cut], &text[end..])).unwrap();
        let e = Shape::<3>::mesh_from_stl(&open).unwrap_err();
        std::fs::remove_file(&open).unwrap();
        assert!(matches!(e, GeometryError::NotClosed { .. }) && e.to_string().contains("open.stl"), "{e}");
        let garbage = temp_path("garbage.stl");
        std::fs::write(&garbage, b"solid x\nfacet normal nonsense\n").unwrap();
        let e = Shape::<3>::mesh_from_stl(&garbage).unwrap_err();
        std::fs::remove_file(&garbage).unwrap();
        assert!(e.to_string().contains("garbage.stl"), "{e}");
        let e = Shape::<2>::mesh_from_stl(Path::new(MISSILE)).unwrap_err();
        assert!(matches!(e, GeometryError::WrongDimension { expected: 3, got: 2, .. }), "{e}");
    }

    #[test]
    fn bad_polygons_are_errors() {
        let bowtie = vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(matches!(Shape::<2>::polygon(bowtie).unwrap_err(), GeometryError::Degenerate { .. }));
        let flat = vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert!(matches!(Shape::<2>::polygon(flat).unwrap_err(), GeometryError::Degenerate { .. }));
        let two = vec![[0.0, 0.0], [1.0, 0.0]];
        assert!(matches!(Shape::<2>::polygon(two).unwrap_err(), GeometryError::Invalid { .. }));
        let nan = vec![[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]];
        assert!(matches!(Shape::<2>::polygon(nan).unwrap_err(), GeometryError::Invalid { .. }));
        // Touching at a vertex is not simple either.
        let touch = vec![[0.0, 0.0], [2.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.0, 2.0], [1.0, 1.0]];
        assert!(Shape::<2>::polygon(touch).is_err());
        let square = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]];
        assert!(close(Shape::<2>::polygon(square).unwrap().mass_properties().volume, 1.0, 1e-15));
        let e = Shape::<3>::polygon(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]).unwrap_err();
        assert!(matches!(e, GeometryError::WrongDimension { expected: 2, got: 3, .. }));
        assert!(matches!(Shape::<2>::mesh(vec![], vec![]).unwrap_err(), GeometryError::WrongDimension { .. }));
    }

    #[test]
    fn centred_moves_the_centroid_to_the_origin() {
        let (v, t) = unit_cube();
        let (c, old) = Shape::<3>::mesh(v, t).unwrap().translated(Vector::<3>::new(1.0, 0.0, 0.0)).centred();
        assert!((old - Vector::<3>::new(1.5, 0.5, 0.5)).norm() < 1e-14);
        assert!(close(c.signed_distance(&Vector::<3>::zeros()), -0.5, 1e-14));
        let (b, old) = Shape::<2>::ball(1.0).translated(Vector::<2>::new(2.0, 3.0)).centred();
        assert_eq!(old, Vector::<2>::new(2.0, 3.0));
        assert_eq!(b.aabb().0, Vector::<2>::new(-1.0, -1.0));
    }

    /// Every sample lies on the boundary and has a neighbour within `spacing`.
    fn check_surface_points<const D: usize>(s: &Shape<D>, spacing: f64, tol: f64) {
        let pts = s.surface_points(spacing);
        assert!(pts.len() > 4);
        for (i, p) in pts.iter().enumerate() {
            assert!(s.signed_distance(p).abs() < tol, "{p:?}: {}", s.signed_distance(p));
            let nearest = pts.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, q)| (p - q).norm()).fold(f64::INFINITY, f64::min);
            assert!(nearest <= spacing * (1.0 + 1e-12) && nearest > 1e-12, "{p:?}: nearest {nearest}");
        }
    }

    #[test]
    fn surface_points_cover_the_boundary() {
        let b3 = Shape::<3>::cuboid(Vector::<3>::new(0.1, 0.2, 0.05)).translated(Vector::<3>::repeat(1.0));
        check_surface_points(&b3, 0.04, 1e-14);
        let pts = b3.surface_points(0.04);
        // 6 x 11 x 4 lattice points minus the 4 x 9 x 2 interior ones.
        assert_eq!(pts.len(), 6 * 11 * 4 - 4 * 9 * 2);
        check_surface_points(&Shape::<2>::cuboid(Vector::<2>::new(0.3, 0.1)), 0.07, 1e-15);
        check_surface_points(&Shape::<2>::ball(0.2), 0.05, 1e-15);
        check_surface_points(&Shape::<3>::ball(0.2), 0.05, 1e-15);
        let l = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]];
        check_surface_points(&Shape::<2>::polygon(l).unwrap(), 0.3, 1e-15);
        let missile = Shape::<3>::mesh_from_stl(Path::new(MISSILE)).unwrap();
        check_surface_points(&missile, 0.025, 1e-9);
        assert_eq!(Shape::<2>::cuboid(Vector::<2>::repeat(1.0)).surface_points(f64::NAN).len(), 4);
    }
}
