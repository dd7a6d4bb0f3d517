//! Closed triangle meshes (3D): checks, signed distance with the sign from
//! angle-weighted pseudo-normals (Bærentzen & Aanæs 2005), mass properties.

use std::collections::HashMap;
use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};

use super::bvh::Bvh;
use super::error::{degenerate, invalid, GeometryError};

/// The part of a triangle nearest to a point.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Feature {
    Vertex(usize),
    /// Edge k runs from corner k to corner k + 1 (mod 3).
    Edge(usize),
    Face,
}

/// Closest point on triangle (a, b, c) to p and its feature (Ericson,
/// Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> (Vector3<f64>, Feature) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, Feature::Vertex(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))), Feature::Edge(1));
    }
    let denom = va + vb + vc;
    if denom > 0.0 {
        return (a + ab * (vb / denom) + ac * (vc / denom), Feature::Face);
    }
    // A degenerate (zero-area) triangle: its nearest point lies on an edge.
    let corners = [a, b, c];
    (0..3)
        .map(|k| {
            let (u, w) = (corners[k], corners[(k + 1) % 3]);
            let e = w - u;
            let len2 = e.norm_squared();
            let t = if len2 > 0.0 { ((p - u).dot(&e) / len2).clamp(0.0, 1.0) } else { 0.0 };
            let f = if t <= 0.0 {
                Feature::Vertex(k)
            } else if t >= 1.0 {
                Feature::Vertex((k + 1) % 3)
            } else {
                Feature::Edge(k)
            };
            (u + e * t, f)
        })
        .min_by(|x, y| (p - x.0).norm_squared().total_cmp(&(p - y.0).norm_squared()))
        .expect("a triangle has three edges")
}

/// A closed, outward-oriented triangle mesh.
#[derive(Clone, Debug)]
pub(super) struct Mesh {
    pub(super) v: Vec<Vector3<f64>>,
    pub(super) t: Vec<[usize; 3]>,
    face_normal: Vec<Vector3<f64>>,
    /// Pseudo-normal of edge k of triangle i: the sum of its two face normals.
    edge_normal: Vec<[Vector3<f64>; 3]>,
    /// Angle-weighted sum of the face normals at each vertex.
    vertex_normal: Vec<Vector3<f64>>,
    pub(super) lo: Vector3<f64>,
    pub(super) hi: Vector3<f64>,
    bvh: Bvh<3>,
}

pub(super) fn xyz(p: &Vector3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// `a · (b × c)` of the corners relative to `r`: six times the signed volume of (r, a, b, c).
fn det_about(r: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> f64 {
    (a - r).dot(&(b - r).cross(&(c - r)))
}

impl Mesh {
    pub(super) fn checked(raw: Vec<[f64; 3]>, triangles: Vec<[usize; 3]>, what: &str) -> Result<Self, GeometryError> {
        if let Some(k) = raw.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(invalid(what, format!("vertex {k} {:?} is not finite", raw[k])));
        }
        if let Some(k) = triangles.iter().position(|t| t.iter().any(|&i| i >= raw.len())) {
            return Err(invalid(what, format!("triangle {k} {:?} indexes past the {} vertices", triangles[k], raw.len())));
        }
        // Merge bitwise-equal vertices (-0 and +0 too) and drop the unused ones.
        let mut index: HashMap<[u64; 3], usize> = HashMap::new();
        let mut v = Vec::new();
        let mut remap = vec![usize::MAX; raw.len()];
        let mut t = Vec::with_capacity(triangles.len());
        for tri in &triangles {
            let tri = tri.map(|i| {
                if remap[i] == usize::MAX {
                    let p = raw[i].map(|x| x + 0.0);
                    remap[i] = *index.entry(p.map(f64::to_bits)).or_insert_with(|| {
                        v.push(Vector3::from(p));
                        v.len() - 1
                    });
                }
                remap[i]
            });
            // A triangle with a repeated corner has no area and no proper edges.
            if tri[0] != tri[1] && tri[1] != tri[2] && tri[2] != tri[0] {
                t.push(tri);
            }
        }
        if t.len() < 4 {
            return Err(degenerate(what, format!("{} proper triangles cannot enclose a volume", t.len())));
        }
        let mut edges: HashMap<(usize, usize), Vec<(usize, bool)>> = HashMap::new();
        for (i, tri) in t.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                edges.entry((a.min(b), a.max(b))).or_default().push((i, a < b));
            }
        }
        let mut bad: Vec<(&(usize, usize), usize)> = edges.iter().filter(|(_, u)| u.len() != 2).map(|(e, u)| (e, u.len())).collect();
        if !bad.is_empty() {
            bad.sort();
            let (&(a, b), uses) = bad[0];
            return Err(GeometryError::NotClosed {
                what: what.to_string(),
                problem: format!(
                    "{} edges are not shared by exactly two triangles, e.g. the edge \
                     from {:?} to {:?} belongs to {uses}",
                    bad.len(),
                    xyz(&v[a]),
                    xyz(&v[b])
                ),
            });
        }
        // Orient each connected component consistently from its first triangle.
        let mut flip: Vec<Option<bool>> = vec![None; t.len()];
        let mut component = vec![0usize; t.len()];
        let mut components = 0;
        for seed in 0..t.len() {
            if flip[seed].is_some() {
                continue;
            }
            flip[seed] = Some(false);
            component[seed] = components;
            let mut queue = vec![seed];
            while let Some(i) = queue.pop() {
                let fi = flip[i].expect("queued triangles are oriented");
                for k in 0..3 {
                    let (a, b) = (t[i][k], t[i][(k + 1) % 3]);
                    let uses = &edges[&(a.min(b), a.max(b))];
                    let (j, forward_j) = if uses[0].0 == i { uses[1] } else { uses[0] };
                    // Consistent neighbours run the shared edge in opposite directions.
                    let fj = fi ^ (forward_j == (a < b));
                    match flip[j] {
                        None => {
                            flip[j] = Some(fj);
                            component[j] = components;
                            queue.push(j);
                        }
                        Some(f) if f != fj => {
                            return Err(GeometryError::NotOrientable {
                                what: what.to_string(),
                                problem: format!("at the edge from {:?} to {:?}", xyz(&v[a]), xyz(&v[b])),
                            });
                        }
                        _ => {}
                    }
                }
            }
            components += 1;
        }
        for (tri, f) in t.iter_mut().zip(&flip) {
            if *f == Some(true) {
                tri.swap(1, 2);
            }
        }
        // Outward means positive enclosed volume, component by component.
        let (lo, hi) = v.iter().fold((v[0], v[0]), |(l, h), p| (l.inf(p), h.sup(p)));
        let r = (lo + hi) * 0.5;
        let mut volume6 = vec![0.0; components];
        for (tri, &c) in t.iter().zip(&component) {
            volume6[c] += det_about(&r, &v[tri[0]], &v[tri[1]], &v[tri[2]]);
        }
        let scale = (hi - lo).norm().powi(3);
        if let Some(c) = volume6.iter().position(|w| w.abs() <= 1e-12 * scale) {
            return Err(degenerate(what, format!("connected part {c} of the mesh encloses no volume")));
        }
        for (tri, &c) in t.iter_mut().zip(&component) {
            if volume6[c] < 0.0 {
                tri.swap(1, 2);
            }
        }
        Ok(Mesh::build(v, t))
    }

    fn build(v: Vec<Vector3<f64>>, t: Vec<[usize; 3]>) -> Self {
        let face_normal: Vec<Vector3<f64>> = t
            .iter()
            .map(|tri| {
                let n = (v[tri[1]] - v[tri[0]]).cross(&(v[tri[2]] - v[tri[0]]));
                let len = n.norm();
                if len > 0.0 {
                    n / len
                } else {
                    Vector3::zeros()
                }
            })
            .collect();
        let mut edge_sum: HashMap<(usize, usize), Vector3<f64>> = HashMap::new();
        let mut vertex_normal = vec![Vector3::zeros(); v.len()];
        for (tri, n) in t.iter().zip(&face_normal) {
            for k in 0..3 {
                let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                *edge_sum.entry((a.min(b), a.max(b))).or_insert_with(Vector3::zeros) += n;
                let (e, f) = (v[b] - v[a], v[c] - v[a]);
                vertex_normal[a] += n * e.cross(&f).norm().atan2(e.dot(&f));
            }
        }
        let edge_normal = t
            .iter()
            .map(|tri| {
                std::array::from_fn(|k| {
                    let (a, b) = (tri[k], tri[(k + 1) % 3]);
                    edge_sum[&(a.min(b), a.max(b))]
                })
            })
            .collect();
        let boxes: Vec<_> = t
            .iter()
            .map(|tri| {
                let [a, b, c] = tri.map(|i| v[i]);
                (a.inf(&b).inf(&c), a.sup(&b).sup(&c))
            })
            .collect();
        let (lo, hi) = v.iter().fold((v[0], v[0]), |(l, h), p| (l.inf(p), h.sup(p)));
        Mesh { face_normal, edge_normal, vertex_normal, lo, hi, bvh: Bvh::new(&boxes), v, t }
    }

    pub(super) fn translated(&self, d: &Vector3<f64>) -> Self {
        Mesh::build(self.v.iter().map(|p| p + d).collect(), self.t.clone())
    }

    fn corners(&self, i: usize) -> [Vector3<f64>; 3] {
        self.t[i].map(|k| self.v[k])
    }

    pub(super) fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        let (i, d2) = self.bvh.nearest(p, |i| {
            let [a, b, c] = self.corners(i);
            (p - closest_on_triangle(p, &a, &b, &c).0).norm_squared()
        });
        let [a, b, c] = self.corners(i);
        let (q, feature) = closest_on_triangle(p, &a, &b, &c);
        let normal = match feature {
            Feature::Face => self.face_normal[i],
            Feature::Edge(k) => self.edge_normal[i][k],
            Feature::Vertex(k) => self.vertex_normal[self.t[i][k]],
        };
        let d = d2.sqrt();
        let s = (p - q).dot(&normal);
        // A vanishing pseudo-normal (folded or degenerate triangles) cannot decide: count windings.
        let inside = if s.abs() <= 1e-12 * d * normal.norm() && d > 0.0 { self.winding_number(p) > 0.5 } else { s < 0.0 };
        if inside {
            -d
        } else {
            d
        }
    }

    /// Sum of the solid angles of the triangles seen from p, over 4π
    /// (Van Oosterom & Strackee 1983).
    pub(super) fn winding_number(&self, p: &Vector3<f64>) -> f64 {
        let mut omega = 0.0;
        for i in 0..self.t.len() {
            let [a, b, c] = self.corners(i).map(|x| x - p);
            let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
            let det = a.dot(&b.cross(&c));
            let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
            omega += 2.0 * det.atan2(den);
        }
        omega / (4.0 * PI)
    }

    /// Volume integrals of 1, x, y, z, x², y², z², xy, yz, zx about `r`
    /// (Eberly, "Polyhedral mass properties (revisited)").
    fn integrals(&self, r: &Vector3<f64>) -> [f64; 10] {
        let sub = |w0: f64, w1: f64, w2: f64| {
            let t0 = w0 + w1;
            let f1 = t0 + w2;
            let t1 = w0 * w0;
            let t2 = t1 + w1 * t0;
            let f2 = t2 + w2 * f1;
            let f3 = w0 * t1 + w1 * t2 + w2 * f2;
            let g0 = f2 + w0 * (f1 + w0);
            let g1 = f2 + w1 * (f1 + w1);
            let g2 = f2 + w2 * (f1 + w2);
            (f1, f2, f3, g0, g1, g2)
        };
        let mut s = [0.0; 10];
        for i in 0..self.t.len() {
            let [p0, p1, p2] = self.corners(i).map(|x| x - r);
            let d = (p1 - p0).cross(&(p2 - p0));
            let (f1x, f2x, f3x, g0x, g1x, g2x) = sub(p0.x, p1.x, p2.x);
            let (_, f2y, f3y, g0y, g1y, g2y) = sub(p0.y, p1.y, p2.y);
            let (_, f2z, f3z, g0z, g1z, g2z) = sub(p0.z, p1.z, p2.z);
            s[0] += d.x * f1x;
            s[1] += d.x * f2x;
            s[2] += d.y * f2y;
            s[3] += d.z * f2z;
            s[4] += d.x * f3x;
            s[5] += d.y * f3y;
            s[6] += d.z * f3z;
            s[7] += d.x * (p0.y * g0x + p1.y * g1x + p2.y * g2x);
            s[8] += d.y * (p0.z * g0y + p1.z * g1y + p2.z * g2y);
            s[9] += d.z * (p0.x * g0z + p1.x * g1z + p2.x * g2z);
        }
        let w = [6.0, 24.0, 24.0, 24.0, 60.0, 60.0, 60.0, 120.0, 120.0, 120.0];
        std::array::from_fn(|k| s[k] / w[k])
    }

    /// Volume, centroid and inertia tensor about the centroid.
    pub(super) fn mass_properties(&self) -> (f64, Vector3<f64>, Matrix3<f64>) {
        let r = (self.lo + self.hi) * 0.5;
        let s = self.integrals(&r);
        let c = r + Vector3::new(s[1], s[2], s[3]) / s[0];
        // Second moments about the centroid itself keep the inertia free of cancellation.
        let s = self.integrals(&c);
        let (m, cm) = (s[0], Vector3::new(s[1], s[2], s[3]) / s[0]);
        let (xx, yy, zz) = (s[4] - m * cm.x * cm.x, s[5] - m * cm.y * cm.y, s[6] - m * cm.z * cm.z);
        let (xy, yz, zx) = (s[7] - m * cm.x * cm.y, s[8] - m * cm.y * cm.z, s[9] - m * cm.z * cm.x);
        let inertia = Matrix3::new(yy + zz, -xy, -zx, -xy, xx + zz, -yz, -zx, -yz, xx + yy);
        (m, c + cm, inertia)
    }
}
