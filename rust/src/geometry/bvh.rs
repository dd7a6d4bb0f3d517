//! A bounding volume hierarchy for the distance queries of polygons and meshes.

use crate::grid::Vector;

/// A bounding volume hierarchy over primitives given by their boxes, split at
/// the median of the longest axis (balanced, so its depth is about log2 n).
#[derive(Clone, Debug)]
pub(super) struct Bvh<const D: usize> {
    nodes: Vec<BvhNode<D>>,
    order: Vec<usize>,
}

/// A leaf (`count > 0`) holds `order[start..start + count]`; an inner node
/// has its left child next to it and its right child at `right`.
#[derive(Clone, Debug)]
struct BvhNode<const D: usize> {
    lo: Vector<D>,
    hi: Vector<D>,
    start: usize,
    count: usize,
    right: usize,
}

const LEAF_SIZE: usize = 4;

impl<const D: usize> Bvh<D> {
    pub(super) fn new(boxes: &[(Vector<D>, Vector<D>)]) -> Self {
        let centres: Vec<Vector<D>> = boxes.iter().map(|(l, h)| (l + h) * 0.5).collect();
        let mut bvh = Bvh { nodes: Vec::with_capacity(2 * boxes.len() / LEAF_SIZE + 1), order: (0..boxes.len()).collect() };
        if !boxes.is_empty() {
            bvh.build(0, boxes.len(), boxes, &centres);
        }
        bvh
    }

    fn build(&mut self, start: usize, end: usize, boxes: &[(Vector<D>, Vector<D>)], centres: &[Vector<D>]) -> usize {
        let idx = self.nodes.len();
        let ids = &mut self.order[start..end];
        let (mut lo, mut hi) = boxes[ids[0]];
        let (mut clo, mut chi) = (centres[ids[0]], centres[ids[0]]);
        for &i in ids.iter() {
            lo = lo.inf(&boxes[i].0);
            hi = hi.sup(&boxes[i].1);
            clo = clo.inf(&centres[i]);
            chi = chi.sup(&centres[i]);
        }
        self.nodes.push(BvhNode { lo, hi, start, count: end - start, right: 0 });
        if end - start <= LEAF_SIZE {
            return idx;
        }
        let axis = (chi - clo).imax();
        let mid = (start + end) / 2;
        ids.select_nth_unstable_by(mid - start, |&a, &b| centres[a][axis].total_cmp(&centres[b][axis]));
        self.nodes[idx].count = 0;
        self.build(start, mid, boxes, centres);
        let right = self.build(mid, end, boxes, centres);
        self.nodes[idx].right = right;
        idx
    }

    fn box_dist2(&self, node: usize, p: &Vector<D>) -> f64 {
        let n = &self.nodes[node];
        (0..D).map(|b| (n.lo[b] - p[b]).max(p[b] - n.hi[b]).max(0.0).powi(2)).sum()
    }

    /// The primitive nearest to `p` by `dist2` (squared distance) and that distance.
    pub(super) fn nearest(&self, p: &Vector<D>, dist2: impl Fn(usize) -> f64) -> (usize, f64) {
        let mut best = (usize::MAX, f64::INFINITY);
        if self.nodes.is_empty() {
            return best;
        }
        // The tree is balanced: 64 levels would need 2^64 primitives.
        let mut stack = [0usize; 64];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let ni = stack[sp];
            if self.box_dist2(ni, p) >= best.1 {
                continue;
            }
            let n = &self.nodes[ni];
            if n.count > 0 {
                for &i in &self.order[n.start..n.start + n.count] {
                    let d = dist2(i);
                    if d < best.1 {
                        best = (i, d);
                    }
                }
                continue;
            }
            let (l, r) = (ni + 1, n.right);
            let (dl, dr) = (self.box_dist2(l, p), self.box_dist2(r, p));
            // Push the farther child first so the nearer one is searched first.
            let (near, far, dfar) = if dl <= dr { (l, r, dr) } else { (r, l, dl) };
            if dfar < best.1 {
                stack[sp] = far;
                sp += 1;
            }
            stack[sp] = near;
            sp += 1;
        }
        best
    }
}
