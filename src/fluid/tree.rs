//! Barnes–Hut acceleration of the velocity induced by many vortex segments (the wake).
//!
//! Each segment is, seen from far away, a vortex particle of vector strength α = Γ (b − a) at its
//! midpoint, inducing u = (1/4π) α × r / |r|³. A box of the octree holds the moments about its centre c
//! of its segments: A = Σ α_i and M = Σ α_i ⊗ d_i (d_i = x_i − c). Expanding r_i = r − d_i to first order,
//!
//! u(x) ≈ (1/4π) [ A × r/|r|³ − w/|r|³ + 3 (M r) × r / |r|⁵ ],   r = x − c,  w_k = ε_kab M_ab.
//!
//! The dipole term matters: a cluster of whole vortex rings has A = 0, and its field is all dipole.
//! A box is accepted when size / distance < θ (the multipole-acceptance criterion); otherwise its
//! children are visited, and leaves are summed directly with the regularised segment kernel. The cost per
//! target is O(log N), so a sweep over all wake points is O(N log N). Each target's sum is traversed in a
//! fixed order, so the result does not depend on the thread schedule. θ = 0 reproduces the direct sum.

use super::biot_savart::{segment, Segment, INV_4PI};
use nalgebra::{Matrix3, Vector3};

const LEAF: usize = 12;

#[derive(Debug, Clone)]
struct Node {
    centre: Vector3<f64>,
    /// Half the largest side of the box bounding the segments (endpoints included).
    size: f64,
    a: Vector3<f64>,
    m: Matrix3<f64>,
    /// Range into the permuted segment array.
    start: usize,
    end: usize,
    /// Children (indices into nodes), empty for a leaf.
    children: Vec<usize>,
}

/// An octree over vortex segments with first-order (dipole) moments.
#[derive(Debug, Clone)]
pub struct SegmentTree {
    segs: Vec<Segment>,
    nodes: Vec<Node>,
    theta: f64,
    rc: f64,
}

impl SegmentTree {
    /// Builds the tree over `segs` with opening angle `theta` and core radius `rc`.
    pub fn build(segs: &[Segment], theta: f64, rc: f64) -> SegmentTree {
        let mut t = SegmentTree { segs: segs.to_vec(), nodes: Vec::new(), theta, rc };
        if !t.segs.is_empty() {
            let n = t.segs.len();
            t.build_node(0, n, 0);
        }
        t
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.segs.len()
    }
    /// Whether the tree holds no segment.
    pub fn is_empty(&self) -> bool {
        self.segs.is_empty()
    }

    fn build_node(&mut self, start: usize, end: usize, depth: usize) -> usize {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for s in &self.segs[start..end] {
            lo = lo.inf(&s.a.inf(&s.b));
            hi = hi.sup(&s.a.sup(&s.b));
        }
        let centre = 0.5 * (lo + hi);
        let size = 0.5 * (hi - lo).max();
        let mut a = Vector3::zeros();
        let mut m = Matrix3::zeros();
        for s in &self.segs[start..end] {
            let al = s.alpha();
            a += al;
            m += al * (s.mid() - centre).transpose();
        }
        let id = self.nodes.len();
        self.nodes.push(Node { centre, size, a, m, start, end, children: Vec::new() });
        if end - start > LEAF && depth < 40 && size > 0.0 {
            // split along the longest axis at the median of midpoints (balanced binary tree)
            let ext = hi - lo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z { 0 } else if ext.y >= ext.z { 1 } else { 2 };
            let mid = start + (end - start) / 2;
            self.segs[start..end].select_nth_unstable_by(mid - start, |p, q| p.mid()[axis].total_cmp(&q.mid()[axis]));
            let c0 = self.build_node(start, mid, depth + 1);
            let c1 = self.build_node(mid, end, depth + 1);
            self.nodes[id].children = vec![c0, c1];
        }
        id
    }

    /// Velocity induced at `x` by all segments of the tree.
    pub fn velocity(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let mut u = Vector3::zeros();
        if self.nodes.is_empty() {
            return u;
        }
        let mut stack = vec![0usize];
        while let Some(id) = stack.pop() {
            let nd = &self.nodes[id];
            let r = x - nd.centre;
            let d = r.norm();
            let accept = self.theta > 0.0 && d > 0.0 && 2.0 * nd.size < self.theta * d && nd.end - nd.start > 2;
            if accept {
                let d3 = d * d * d;
                let w = Vector3::new(nd.m[(1, 2)] - nd.m[(2, 1)], nd.m[(2, 0)] - nd.m[(0, 2)], nd.m[(0, 1)] - nd.m[(1, 0)]);
                u += INV_4PI * (nd.a.cross(&r) / d3 - w / d3 + 3.0 * (nd.m * r).cross(&r) / (d3 * d * d));
            } else if nd.children.is_empty() {
                for s in &self.segs[nd.start..nd.end] {
                    u += s.gamma * segment(x, &s.a, &s.b, self.rc.max(s.core));
                }
            } else {
                // visit children in a fixed order
                for &c in nd.children.iter().rev() {
                    stack.push(c);
                }
            }
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::super::biot_savart::direct_sum;
    use super::*;

    /// A pseudo-random rolled-up sheet of rings: the tree agrees with the direct sum.
    #[test]
    fn tree_matches_direct_sum() {
        let mut segs = Vec::new();
        let mut s = 1u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..3000 {
            let p = Vector3::new(rnd(), rnd(), rnd() * 0.3);
            let q = p + 0.02 * Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5);
            segs.push(Segment { a: p, b: q, gamma: rnd() - 0.5, core: 0.0 });
        }
        let tree = SegmentTree::build(&segs, 0.4, 1e-3);
        let mut err: f64 = 0.0;
        let mut mag: f64 = 0.0;
        for k in 0..50 {
            let x = Vector3::new(0.02 * k as f64, 0.5, 0.15);
            let ud = direct_sum(&x, &segs, 1e-3);
            let ut = tree.velocity(&x);
            err = err.max((ud - ut).norm());
            mag = mag.max(ud.norm());
        }
        assert!(err < 5e-3 * mag, "tree error {err:e} vs max |u| {mag:e}");
    }
}
