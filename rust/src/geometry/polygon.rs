//! Simple polygons (2D): checks, signed distance with the sign from
//! pseudo-normals, mass properties.

use nalgebra::Vector2;

use crate::grid::Vector;

use super::bvh::Bvh;
use super::error::{degenerate, invalid, GeometryError};

/// A simple polygon, counter-clockwise.
#[derive(Clone, Debug)]
pub(super) struct Polygon {
    pub(super) v: Vec<Vector2<f64>>,
    /// Outward unit normal of edge i (from vertex i to i + 1).
    edge_normal: Vec<Vector2<f64>>,
    /// Sum of the unit normals of the two edges at vertex i.
    vertex_normal: Vec<Vector2<f64>>,
    pub(super) lo: Vector2<f64>,
    pub(super) hi: Vector2<f64>,
    bvh: Bvh<2>,
}

pub(super) fn cross2(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Twice the signed area of triangle (a, b, c).
fn orient2(a: &Vector2<f64>, b: &Vector2<f64>, c: &Vector2<f64>) -> f64 {
    cross2(&(b - a), &(c - a))
}

/// Whether the closed segments [p, q] and [r, s] have a point in common.
fn segments_touch(p: &Vector2<f64>, q: &Vector2<f64>, r: &Vector2<f64>, s: &Vector2<f64>) -> bool {
    let (d1, d2) = (orient2(r, s, p), orient2(r, s, q));
    let (d3, d4) = (orient2(p, q, r), orient2(p, q, s));
    let on = |a: &Vector2<f64>, b: &Vector2<f64>, x: &Vector2<f64>| x.x >= a.x.min(b.x) && x.x <= a.x.max(b.x) && x.y >= a.y.min(b.y) && x.y <= a.y.max(b.y);
    (d1 * d2 < 0.0 && d3 * d4 < 0.0) || (d1 == 0.0 && on(r, s, p)) || (d2 == 0.0 && on(r, s, q)) || (d3 == 0.0 && on(p, q, r)) || (d4 == 0.0 && on(p, q, s))
}

/// Closest point on segment [a, b] to p as the parameter t in [0, 1].
pub(super) fn segment_parameter(p: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let e = b - a;
    ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0)
}

impl Polygon {
    pub(super) fn checked(raw: Vec<[f64; 2]>, what: &str) -> Result<Self, GeometryError> {
        if raw.len() < 3 {
            return Err(invalid(what, format!("a polygon needs at least 3 vertices, got {}", raw.len())));
        }
        if let Some(k) = raw.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(invalid(what, format!("vertex {k} {:?} is not finite", raw[k])));
        }
        let mut v: Vec<Vector2<f64>> = Vec::with_capacity(raw.len());
        for p in &raw {
            let p = Vector2::new(p[0], p[1]);
            if v.last() != Some(&p) {
                v.push(p);
            }
        }
        while v.len() > 1 && v.first() == v.last() {
            v.pop();
        }
        if v.len() < 3 {
            return Err(degenerate(what, "fewer than 3 distinct vertices"));
        }
        let n = v.len();
        let area2: f64 = (0..n).map(|i| cross2(&(v[i] - v[0]), &(v[(i + 1) % n] - v[0]))).sum();
        let (lo, hi) = v.iter().fold((v[0], v[0]), |(l, h), p| (l.inf(p), h.sup(p)));
        if area2.abs() <= 1e-12 * (hi - lo).norm_squared() {
            return Err(degenerate(what, "the polygon has zero area"));
        }
        if area2 < 0.0 {
            v.reverse();
        }
        for i in 0..n {
            let (a, b) = (v[i], v[(i + 1) % n]);
            let c = v[(i + 2) % n];
            // Adjacent edges meet at their shared vertex only, unless they fold back.
            let (e, f) = (b - a, c - b);
            if cross2(&e, &f).abs() <= 1e-14 * e.norm() * f.norm() && e.dot(&f) < 0.0 {
                return Err(degenerate(what, format!("the polygon folds back on itself at vertex {b:?}")));
            }
            for j in i + 2..n {
                if i == 0 && j == n - 1 {
                    continue;
                }
                let (r, s) = (v[j], v[(j + 1) % n]);
                if segments_touch(&a, &b, &r, &s) {
                    return Err(degenerate(
                        what,
                        format!("the polygon is not simple: edge {:?}-{:?} meets edge {:?}-{:?}", [a.x, a.y], [b.x, b.y], [r.x, r.y], [s.x, s.y]),
                    ));
                }
            }
        }
        Ok(Polygon::build(v))
    }

    fn build(v: Vec<Vector2<f64>>) -> Self {
        let n = v.len();
        let edge_normal: Vec<Vector2<f64>> = (0..n)
            .map(|i| {
                let e = v[(i + 1) % n] - v[i];
                Vector2::new(e.y, -e.x).normalize()
            })
            .collect();
        let vertex_normal = (0..n).map(|i| edge_normal[(i + n - 1) % n] + edge_normal[i]).collect();
        let boxes: Vec<_> = (0..n).map(|i| (v[i].inf(&v[(i + 1) % n]), v[i].sup(&v[(i + 1) % n]))).collect();
        let (lo, hi) = v.iter().fold((v[0], v[0]), |(l, h), p| (l.inf(p), h.sup(p)));
        Polygon { edge_normal, vertex_normal, lo, hi, bvh: Bvh::new(&boxes), v }
    }

    pub(super) fn translated(&self, t: &Vector2<f64>) -> Self {
        Polygon::build(self.v.iter().map(|p| p + t).collect())
    }

    pub(super) fn signed_distance(&self, p: &Vector2<f64>) -> f64 {
        let n = self.v.len();
        let seg = |i: usize| {
            let (a, b) = (self.v[i], self.v[(i + 1) % n]);
            let t = segment_parameter(p, &a, &b);
            (t, a + (b - a) * t)
        };
        let (i, d2) = self.bvh.nearest(&Vector::<2>::new(p.x, p.y), |i| (p - seg(i).1).norm_squared());
        let (t, q) = seg(i);
        let normal = if t <= 0.0 {
            self.vertex_normal[i]
        } else if t >= 1.0 {
            self.vertex_normal[(i + 1) % n]
        } else {
            self.edge_normal[i]
        };
        let d = d2.sqrt();
        if (p - q).dot(&normal) < 0.0 {
            -d
        } else {
            d
        }
    }

    /// Area, centroid and polar moment about the centroid (Green's theorem).
    pub(super) fn mass_properties(&self) -> (f64, Vector2<f64>, f64) {
        let n = self.v.len();
        let r = self.v[0];
        let mut area2 = 0.0;
        let mut first = Vector2::zeros();
        for i in 0..n {
            let (a, b) = (self.v[i] - r, self.v[(i + 1) % n] - r);
            let w = cross2(&a, &b);
            area2 += w;
            first += (a + b) * w;
        }
        let area = 0.5 * area2;
        let c = r + first / (3.0 * area2);
        // Second pass about the centroid avoids the cancellation of the parallel-axis shift.
        let mut j = 0.0;
        for i in 0..n {
            let (a, b) = (self.v[i] - c, self.v[(i + 1) % n] - c);
            j += cross2(&a, &b) * (a.dot(&a) + a.dot(&b) + b.dot(&b));
        }
        (area, c, j / 12.0)
    }
}
