//! Hexahedral meshes: the structured wing generator and named node / face / element sets.
//!
//! Frames follow CONTRACT.md: span along +y from the root (y = 0) to the tip (y = length), chord along x
//! centred on x = 0, thickness along z centred on z = 0. Element node order is the Abaqus/VTK/Gmsh order
//! (see [`super::hex8::NODE_XI`]); in the generator the local axes ξ, η, ζ follow x, y, z.
//!
//! Named sets produced by [`Mesh::derive_wing_sets`] (and therefore by the generator and the importers):
//! node sets `root`, `tip`, `upper`, `lower`, `mid` (mid-surface nodes, when the mesh has them),
//! `tip_edge` (tip nodes on the mid-surface, or on both surfaces when there is no mid-surface layer) and
//! `tip_mid` (the nodes whose average is the tip's mid-chord mid-surface point); face sets `upper`, `lower`,
//! `root`, `tip` as `(element, local face)` pairs with the local faces of [`super::hex8::FACES`].

use super::hex8::{self, FACES};
use std::collections::{BTreeMap, HashMap};
use thiserror::Error;

/// A mesh problem, naming the element, node or value at fault.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MeshError {
    /// A dimension is not positive and finite.
    #[error("mesh {name} must be positive and finite, got {value}")]
    Dimension {
        /// Which dimension.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A division count is zero.
    #[error("mesh divisions must all be at least 1, got {0:?}")]
    Divisions([usize; 3]),
    /// An element refers to a node that does not exist.
    #[error("element {element} refers to node index {node}, but the mesh has {n_nodes} nodes")]
    NodeIndex {
        /// Element index (0-based).
        element: usize,
        /// Node index referred to.
        node: usize,
        /// Number of nodes.
        n_nodes: usize,
    },
    /// An element is inverted or degenerate.
    #[error("element {element} is inverted or degenerate (minimum Jacobian determinant {min_jacobian:.3e})")]
    Inverted {
        /// Element index (0-based).
        element: usize,
        /// Smallest Jacobian determinant found.
        min_jacobian: f64,
    },
    /// The mesh has no elements.
    #[error("the mesh has no elements")]
    Empty,
    /// A required set is missing or empty.
    #[error("the mesh has no (or an empty) node set named '{0}'")]
    MissingSet(String),
}

/// An unstructured mesh of 8-node bricks with named sets.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Reference node coordinates (m).
    pub nodes: Vec<[f64; 3]>,
    /// Element connectivity (0-based node indices, Abaqus/VTK order).
    pub elements: Vec<[usize; 8]>,
    /// Named node sets (sorted node indices).
    pub node_sets: BTreeMap<String, Vec<usize>>,
    /// Named face sets: `(element, local face 0..6)`.
    pub face_sets: BTreeMap<String, Vec<(usize, usize)>>,
    /// Named element sets.
    pub element_sets: BTreeMap<String, Vec<usize>>,
}

/// The structured generator (an alias so that `StructuredMesh::wing(..)` reads naturally).
pub type StructuredMesh = Mesh;

impl Mesh {
    /// Structured box `[origin, origin + size]` with `divisions = [nx, ny, nz]` elements along x, y, z,
    /// with the wing sets derived (root at the lowest y, tip at the highest y).
    pub fn block(origin: [f64; 3], size: [f64; 3], divisions: [usize; 3]) -> Result<Mesh, MeshError> {
        for (name, v) in [("size x", size[0]), ("size y", size[1]), ("size z", size[2])] {
            if !(v.is_finite() && v > 0.0) {
                return Err(MeshError::Dimension { name, value: v });
            }
        }
        if divisions.contains(&0) {
            return Err(MeshError::Divisions(divisions));
        }
        let [nx, ny, nz] = divisions;
        let id = |i: usize, j: usize, k: usize| i + (nx + 1) * (j + (ny + 1) * k);
        let mut nodes = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
        for k in 0..=nz {
            for j in 0..=ny {
                for i in 0..=nx {
                    nodes.push([
                        origin[0] + size[0] * i as f64 / nx as f64,
                        origin[1] + size[1] * j as f64 / ny as f64,
                        origin[2] + size[2] * k as f64 / nz as f64,
                    ]);
                }
            }
        }
        let mut elements = Vec::with_capacity(nx * ny * nz);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    elements.push([
                        id(i, j, k),
                        id(i + 1, j, k),
                        id(i + 1, j + 1, k),
                        id(i, j + 1, k),
                        id(i, j, k + 1),
                        id(i + 1, j, k + 1),
                        id(i + 1, j + 1, k + 1),
                        id(i, j + 1, k + 1),
                    ]);
                }
            }
        }
        let mut m = Mesh { nodes, elements, ..Default::default() };
        m.derive_wing_sets();
        Ok(m)
    }

    /// The rectangular wing of CONTRACT.md: `length` along +y, `chord` along x, `thickness` along z, with
    /// `divisions = [span, chord, thickness]` elements (`[40, 16, 4]` is the paper's mesh).
    pub fn wing(length: f64, chord: f64, thickness: f64, divisions: [usize; 3]) -> Result<Mesh, MeshError> {
        for (name, v) in [("length", length), ("chord", chord), ("thickness", thickness)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(MeshError::Dimension { name, value: v });
            }
        }
        let [ns, nc, nt] = divisions;
        Mesh::block([-0.5 * chord, 0.0, -0.5 * thickness], [chord, length, thickness], [nc, ns, nt])
            .map_err(|e| match e {
                MeshError::Divisions(_) => MeshError::Divisions(divisions),
                e => e,
            })
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Number of degrees of freedom (3 per node).
    pub fn n_dofs(&self) -> usize {
        3 * self.nodes.len()
    }

    /// Reference coordinates of element `e`'s nodes.
    #[inline]
    pub fn element_coords(&self, e: usize) -> [[f64; 3]; 8] {
        let c = &self.elements[e];
        std::array::from_fn(|a| self.nodes[c[a]])
    }

    /// Total reference volume.
    pub fn volume(&self) -> f64 {
        (0..self.elements.len()).map(|e| hex8::volume(&self.element_coords(e)).unwrap_or(0.0)).sum()
    }

    /// Bounding box `(min, max)`.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.nodes {
            for i in 0..3 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        (lo, hi)
    }

    /// Checks node indices and that no element is inverted or degenerate.
    pub fn validate(&self) -> Result<(), MeshError> {
        if self.elements.is_empty() {
            return Err(MeshError::Empty);
        }
        let n = self.nodes.len();
        for (e, c) in self.elements.iter().enumerate() {
            if let Some(&node) = c.iter().find(|&&a| a >= n) {
                return Err(MeshError::NodeIndex { element: e, node, n_nodes: n });
            }
            if (0..8).any(|a| (a + 1..8).any(|b| c[a] == c[b])) {
                return Err(MeshError::Inverted { element: e, min_jacobian: 0.0 });
            }
            let x = self.element_coords(e);
            let scale = hex8::volume(&x).unwrap_or(0.0).abs().max(f64::MIN_POSITIVE);
            let mj = hex8::min_jacobian(&x);
            // det J is volume/8 for an undistorted brick: flag non-positive or vanishing determinants
            if !(mj > 1e-10 * scale / 8.0) || !mj.is_finite() {
                return Err(MeshError::Inverted { element: e, min_jacobian: mj });
            }
        }
        Ok(())
    }

    /// A required non-empty node set.
    pub fn node_set(&self, name: &str) -> Result<&[usize], MeshError> {
        match self.node_sets.get(name) {
            Some(s) if !s.is_empty() => Ok(s),
            _ => Err(MeshError::MissingSet(name.to_string())),
        }
    }

    /// Applies `f` to every node's reference coordinates (e.g. to taper or twist a generated block).
    /// The sets are re-derived afterwards.
    pub fn map_nodes(&mut self, f: impl Fn([f64; 3]) -> [f64; 3]) {
        for p in self.nodes.iter_mut() {
            *p = f(*p);
        }
        let root = self.node_sets.get("root").cloned();
        self.derive_wing_sets();
        if let Some(r) = root {
            self.node_sets.insert("root".into(), r);
        }
    }

    /// Boundary faces `(element, local face)`: faces that belong to exactly one element.
    pub fn boundary_faces(&self) -> Vec<(usize, usize)> {
        let mut count: HashMap<[usize; 4], (usize, usize, usize)> = HashMap::new();
        for (e, c) in self.elements.iter().enumerate() {
            for (f, face) in FACES.iter().enumerate() {
                let mut key = [c[face[0]], c[face[1]], c[face[2]], c[face[3]]];
                key.sort_unstable();
                count.entry(key).and_modify(|v| v.2 += 1).or_insert((e, f, 1));
            }
        }
        let mut out: Vec<(usize, usize)> =
            count.into_values().filter(|v| v.2 == 1).map(|v| (v.0, v.1)).collect();
        out.sort_unstable();
        out
    }

    /// Outward reference normal (not normalised; length ~ face area / 4) and centroid of a face.
    pub fn face_normal_centroid(&self, e: usize, f: usize) -> ([f64; 3], [f64; 3]) {
        let c = &self.elements[e];
        let p: [[f64; 3]; 4] = std::array::from_fn(|i| self.nodes[c[FACES[f][i]]]);
        let d1: [f64; 3] = std::array::from_fn(|i| p[2][i] - p[0][i]);
        let d2: [f64; 3] = std::array::from_fn(|i| p[3][i] - p[1][i]);
        let n = [d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0]];
        let cen = std::array::from_fn(|i| 0.25 * (p[0][i] + p[1][i] + p[2][i] + p[3][i]));
        (n, cen)
    }

    /// (Re)derives the wing sets from the geometry: root/tip by the extreme y, upper/lower by the outward
    /// normal of the boundary faces (|n_z| dominant), mid-surface by z ≈ 0, and `tip_mid`. A `root` set
    /// already present (e.g. read from a file) is kept.
    pub fn derive_wing_sets(&mut self) {
        let (lo, hi) = self.bounds();
        let span = hi[1] - lo[1];
        let tol = 1e-9 * span.max(hi[0] - lo[0]).max(hi[2] - lo[2]);
        let by = |pred: &dyn Fn(&[f64; 3]) -> bool| -> Vec<usize> {
            self.nodes.iter().enumerate().filter(|(_, p)| pred(p)).map(|(i, _)| i).collect()
        };
        let root = by(&|p| (p[1] - lo[1]).abs() <= tol);
        let tip = by(&|p| (p[1] - hi[1]).abs() <= tol);
        let mut faces: BTreeMap<&str, Vec<(usize, usize)>> = BTreeMap::new();
        for (e, f) in self.boundary_faces() {
            let (n, _) = self.face_normal_centroid(e, f);
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let name = if n[2] > 0.7 * len {
                "upper"
            } else if n[2] < -0.7 * len {
                "lower"
            } else if n[1] < -0.7 * len {
                "root"
            } else if n[1] > 0.7 * len {
                "tip"
            } else {
                continue;
            };
            faces.entry(name).or_default().push((e, f));
        }
        let face_nodes = |list: &Vec<(usize, usize)>| -> Vec<usize> {
            let mut v: Vec<usize> =
                list.iter().flat_map(|&(e, f)| FACES[f].iter().map(move |&a| (e, a))).map(|(e, a)| self.elements[e][a]).collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        let upper = faces.get("upper").map(face_nodes).unwrap_or_default();
        let lower = faces.get("lower").map(face_nodes).unwrap_or_default();
        let mid = by(&|p| p[2].abs() <= tol);
        let tip_edge: Vec<usize> = if tip.iter().any(|&i| self.nodes[i][2].abs() <= tol) {
            tip.iter().copied().filter(|&i| self.nodes[i][2].abs() <= tol).collect()
        } else {
            tip.clone()
        };
        // tip_mid: among tip nodes, those with the smallest |x|, then among them the smallest |z|
        // (for an odd layer count the upper and lower nodes tie and their average is on the mid-surface)
        let min_abs = |set: &[usize], c: usize| set.iter().map(|&i| self.nodes[i][c].abs()).fold(f64::INFINITY, f64::min);
        let mx = min_abs(&tip, 0);
        let near_x: Vec<usize> = tip.iter().copied().filter(|&i| self.nodes[i][0].abs() <= mx + tol).collect();
        let mz = min_abs(&near_x, 2);
        let tip_mid: Vec<usize> = near_x.iter().copied().filter(|&i| self.nodes[i][2].abs() <= mz + tol).collect();
        let keep_root = self.node_sets.get("root").filter(|s| !s.is_empty()).cloned();
        for (name, set) in [
            ("root", keep_root.unwrap_or(root)),
            ("tip", tip),
            ("upper", upper),
            ("lower", lower),
            ("mid", mid),
            ("tip_edge", tip_edge),
            ("tip_mid", tip_mid),
        ] {
            self.node_sets.insert(name.to_string(), set);
        }
        for (name, list) in faces {
            self.face_sets.insert(name.to_string(), list);
        }
    }

    /// All three DOFs of the nodes of a set, as a DOF mask (`true` = prescribed); node indices out of
    /// range are ignored (the solvers reject them before calling this).
    pub fn clamp_mask(&self, nodes: &[usize]) -> Vec<bool> {
        let mut m = vec![false; self.n_dofs()];
        for &n in nodes.iter().filter(|&&n| n < self.n_nodes()) {
            m[3 * n..3 * n + 3].iter_mut().for_each(|v| *v = true);
        }
        m
    }
}

/// The MacNeal–Harder (1985) distorted solid patch: a unit cube around 8 interior nodes, 7 elements
/// (the standard patch test of solid elements; no named sets).
pub fn macneal_harder_patch() -> Mesh {
    let outer: [[f64; 3]; 8] = std::array::from_fn(|a| {
        let xi = hex8::NODE_XI[a];
        [0.5 * (xi[0] + 1.0), 0.5 * (xi[1] + 1.0), 0.5 * (xi[2] + 1.0)]
    });
    let inner = [
        [0.249, 0.342, 0.192],
        [0.826, 0.288, 0.288],
        [0.850, 0.649, 0.263],
        [0.273, 0.750, 0.230],
        [0.320, 0.186, 0.643],
        [0.677, 0.305, 0.683],
        [0.788, 0.693, 0.644],
        [0.165, 0.745, 0.702],
    ];
    let mut nodes: Vec<[f64; 3]> = outer.to_vec();
    nodes.extend_from_slice(&inner);
    let mut elements = vec![[8, 9, 10, 11, 12, 13, 14, 15]];
    for face in hex8::FACES {
        let mut e = [face[0], face[1], face[2], face[3], face[0] + 8, face[1] + 8, face[2] + 8, face[3] + 8];
        let x: [[f64; 3]; 8] = std::array::from_fn(|a| nodes[e[a]]);
        if hex8::volume(&x).is_err() {
            e = [e[4], e[5], e[6], e[7], e[0], e[1], e[2], e[3]];
        }
        elements.push(e);
    }
    Mesh { nodes, elements, ..Default::default() }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn paper_wing_mesh_counts_and_sets() {
        let m = Mesh::wing(0.05, 0.02, 1.7e-4, [40, 16, 4]).unwrap();
        assert_eq!(m.elements.len(), 2560);
        assert_eq!(m.n_nodes(), 41 * 17 * 5);
        assert_eq!(m.node_set("root").unwrap().len(), 17 * 5);
        assert_eq!(m.node_set("tip_edge").unwrap().len(), 17);
        assert_eq!(m.node_set("tip_mid").unwrap().len(), 1);
        assert_eq!(m.face_sets["upper"].len(), 640);
        assert_eq!(m.face_sets["lower"].len(), 640);
        assert_eq!(m.face_sets["root"].len(), 64);
        m.validate().unwrap();
        let v = m.volume();
        assert!((v - 0.05 * 0.02 * 1.7e-4).abs() < 1e-12 * v);
        let one = Mesh::wing(0.05, 0.02, 1.7e-4, [40, 16, 1]).unwrap();
        assert_eq!(one.node_set("tip_mid").unwrap().len(), 2);
        assert!(one.node_sets["mid"].is_empty());
    }
    #[test]
    fn generator_rejects_bad_input() {
        assert!(matches!(Mesh::wing(0.0, 1.0, 1.0, [1, 1, 1]), Err(MeshError::Dimension { name: "length", .. })));
        assert_eq!(Mesh::wing(1.0, 1.0, 1.0, [0, 1, 1]), Err(MeshError::Divisions([0, 1, 1])));
    }
    #[test]
    fn inverted_element_is_named() {
        let mut m = Mesh::wing(1.0, 1.0, 1.0, [2, 1, 1]).unwrap();
        m.elements[1].swap(0, 4);
        m.elements[1].swap(1, 5);
        m.elements[1].swap(2, 6);
        m.elements[1].swap(3, 7);
        assert!(matches!(m.validate(), Err(MeshError::Inverted { element: 1, .. })));
    }
}
