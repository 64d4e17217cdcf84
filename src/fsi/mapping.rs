//! Conservative interface mapping between the structure's mid-surface and the fluid lattice.
//!
//! **Motion, structure → fluid.** Each lattice grid point `g` (reference position on the planform, z = 0)
//! is located once, in the reference configuration, on the structure's `upper` and `lower` face sets: the
//! face whose (x, y) projection contains it and its bilinear coordinates there. The grid point then follows
//! the mean of the two faces' interpolated positions — the brick's mid-surface — so that
//! `x_g = Σ_n H_gn x_n` and `v_g = Σ_n H_gn v_n` with a sparse `H` (8 nodes per row, weights summing to 1,
//! exact for fields linear in the reference coordinates). The fluid's load points (ring centroids of the
//! UVLM, collocation points of the quasi-steady model) are fixed linear combinations of the grid points,
//! `p_k = Σ_g G_kg x_g` ([`LoadPoints`], read off the lattice's own placement rules).
//!
//! **Loads, fluid → structure.** A force `F_k` at load point k is returned as `f_n = Σ_k (G H)_kn F_k`,
//! the transpose of the motion interpolation. Hence the power is the same on both sides for any motion,
//! `Σ_k F_k · v_k = Σ_n f_n · v_n` (to round-off), the total force is preserved (rows of G H sum to 1) and
//! so is the moment about any point whenever `p_k = (G H x)_k`, i.e. when the fluid lattice is placed on the
//! mapped structure (Farhat, Lesoinne & LeTallec 1998, conservative load transfer; de Boer, van Zuijlen &
//! Bijl 2007 for the transpose-interpolation form).

use crate::fem::assembly::spmv;
use crate::fem::hex8::FACES;
use crate::fem::mesh::Mesh;
use crate::fluid::lattice::Lattice;
use faer::sparse::{SparseColMat, Triplet};
use nalgebra::{Matrix2, Vector2, Vector3};

/// Mapping failures, naming the point at fault.
#[derive(Debug, thiserror::Error)]
pub enum MappingError {
    /// A face set the mapping needs is missing.
    #[error("the structural mesh has no (or an empty) face set '{0}' (needed to find its mid-surface)")]
    MissingFaces(&'static str),
    /// A lattice point is not over the structure.
    #[error(
        "lattice grid point {index} at (x, y) = ({x:.6e}, {y:.6e}) m lies outside the structure's {set} surface \
         (by {distance:.3e} in face coordinates): the lattice planform must match the wing's"
    )]
    Outside {
        /// Grid index.
        index: usize,
        /// Coordinates.
        x: f64,
        /// Coordinates.
        y: f64,
        /// Face set searched.
        set: &'static str,
        /// How far outside the best face (0..1 face coordinates).
        distance: f64,
    },
    /// Sparse matrix assembly failed.
    #[error("interface mapping matrix: {0}")]
    Sparse(String),
}

/// A sparse linear map from `n_in` 3-vectors to `n_out` 3-vectors (same weights for x, y, z) and its
/// transpose.
#[derive(Debug, Clone)]
struct Weights {
    fwd: SparseColMat<usize, f64>,
    rev: SparseColMat<usize, f64>,
}

impl Weights {
    fn new(n_out: usize, n_in: usize, entries: &[(usize, usize, f64)]) -> Result<Weights, MappingError> {
        let f: Vec<_> = entries.iter().map(|&(o, i, w)| Triplet::new(o, i, w)).collect();
        let r: Vec<_> = entries.iter().map(|&(o, i, w)| Triplet::new(i, o, w)).collect();
        let fwd = SparseColMat::try_new_from_triplets(n_out, n_in, &f).map_err(|e| MappingError::Sparse(format!("{e:?}")))?;
        let rev = SparseColMat::try_new_from_triplets(n_in, n_out, &r).map_err(|e| MappingError::Sparse(format!("{e:?}")))?;
        Ok(Weights { fwd, rev })
    }

    fn apply(m: &SparseColMat<usize, f64>, x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let mut out = vec![Vector3::zeros(); m.nrows()];
        let mut y = vec![0.0; m.nrows()];
        for c in 0..3 {
            let xc: Vec<f64> = x.iter().map(|v| v[c]).collect();
            spmv(m, &xc, &mut y);
            for (o, v) in out.iter_mut().zip(&y) {
                o[c] = *v;
            }
        }
        out
    }
}

/// Inverse bilinear map of `p` on the quadrilateral `q` (corners in cyclic order, (x, y) only):
/// `(ξ, η) ∈ [0, 1]²` inside; Newton from the centre.
fn inverse_bilinear(q: &[Vector2<f64>; 4], p: &Vector2<f64>) -> Option<(f64, f64)> {
    let (mut s, mut t) = (0.5, 0.5);
    for _ in 0..30 {
        let x = (1.0 - s) * (1.0 - t) * q[0] + s * (1.0 - t) * q[1] + s * t * q[2] + (1.0 - s) * t * q[3];
        let ds = (1.0 - t) * (q[1] - q[0]) + t * (q[2] - q[3]);
        let dt = (1.0 - s) * (q[3] - q[0]) + s * (q[2] - q[1]);
        let r = x - p;
        let j = Matrix2::from_columns(&[ds, dt]);
        let d = j.try_inverse()? * r;
        s -= d.x;
        t -= d.y;
        if d.norm() < 1e-14 {
            break;
        }
    }
    (s.is_finite() && t.is_finite()).then_some((s, t))
}

/// The structure ↔ lattice-grid interpolation `H` (module notes).
#[derive(Debug, Clone)]
pub struct Mapping {
    /// Grid points.
    n_grid: usize,
    h: Weights,
}

impl Mapping {
    /// Locates the reference grid points `grid` (z ignored) on the mean of the mesh's `upper` and `lower`
    /// face sets.
    pub fn mid_surface(mesh: &Mesh, grid: &[Vector3<f64>]) -> Result<Mapping, MappingError> {
        let mut entries = Vec::with_capacity(8 * grid.len());
        for set in ["upper", "lower"] {
            let faces = mesh.face_sets.get(set).filter(|f| !f.is_empty()).ok_or(MappingError::MissingFaces(set))?;
            let quads: Vec<([usize; 4], [Vector2<f64>; 4])> = faces
                .iter()
                .map(|&(e, f)| {
                    let ids: [usize; 4] = std::array::from_fn(|a| mesh.elements[e][FACES[f][a]]);
                    (ids, ids.map(|n| Vector2::new(mesh.nodes[n][0], mesh.nodes[n][1])))
                })
                .collect();
            for (g, p) in grid.iter().enumerate() {
                let p2 = Vector2::new(p.x, p.y);
                let mut best: Option<(f64, usize, f64, f64)> = None;
                for (qi, (_, q)) in quads.iter().enumerate() {
                    if let Some((s, t)) = inverse_bilinear(q, &p2) {
                        let out = [-s, s - 1.0, -t, t - 1.0].into_iter().fold(0.0f64, f64::max);
                        if best.is_none_or(|b| out < b.0) {
                            best = Some((out, qi, s, t));
                        }
                    }
                }
                let (out, qi, s, t) = best.unwrap_or((f64::INFINITY, 0, 0.0, 0.0));
                if out > 1e-8 {
                    return Err(MappingError::Outside { index: g, x: p.x, y: p.y, set, distance: out });
                }
                let (s, t) = (s.clamp(0.0, 1.0), t.clamp(0.0, 1.0));
                let w = [(1.0 - s) * (1.0 - t), s * (1.0 - t), s * t, (1.0 - s) * t];
                for (a, &n) in quads[qi].0.iter().enumerate() {
                    entries.push((g, n, 0.5 * w[a]));
                }
            }
        }
        Ok(Mapping { n_grid: grid.len(), h: Weights::new(grid.len(), mesh.n_nodes(), &entries)? })
    }

    /// Number of lattice grid points.
    pub fn n_grid(&self) -> usize {
        self.n_grid
    }

    /// Interpolates a nodal field (3 values per node, e.g. positions X + u, velocities, accelerations) to
    /// the grid points.
    pub fn to_grid(&self, nodal: &[f64]) -> Vec<Vector3<f64>> {
        let x: Vec<Vector3<f64>> = nodal.chunks_exact(3).map(|c| Vector3::new(c[0], c[1], c[2])).collect();
        Weights::apply(&self.h.fwd, &x)
    }

    /// Current positions `X + u` of the grid points.
    pub fn grid_positions(&self, mesh: &Mesh, u: &[f64]) -> Vec<Vector3<f64>> {
        let x: Vec<f64> = mesh.nodes.iter().zip(u.chunks_exact(3)).flat_map(|(p, d)| [p[0] + d[0], p[1] + d[1], p[2] + d[2]]).collect();
        self.to_grid(&x)
    }

    /// Nodal forces (global vector, 3 per node) equivalent to grid-point forces: `Hᵀ f`.
    pub fn to_nodes(&self, grid_forces: &[Vector3<f64>]) -> Vec<f64> {
        Weights::apply(&self.h.rev, grid_forces).iter().flat_map(|v| [v.x, v.y, v.z]).collect()
    }
}

/// The fluid's load points as fixed linear combinations of the lattice grid points, `p = G x_grid`, read
/// off the lattice's own placement rules (so that they hold for every shape).
#[derive(Debug, Clone)]
pub struct LoadPoints {
    g: Weights,
    n: usize,
}

impl LoadPoints {
    fn probe(l: &Lattice, eval: impl Fn(&Lattice, &[Vector3<f64>]) -> Vec<Vector3<f64>>) -> Result<LoadPoints, MappingError> {
        let ng = l.grid.len();
        let mut entries = Vec::new();
        let mut e = vec![Vector3::zeros(); ng];
        let mut n = 0;
        for g in 0..ng {
            e[g] = Vector3::new(1.0, 0.0, 0.0);
            let w = eval(l, &e);
            n = w.len();
            for (k, v) in w.iter().enumerate() {
                if v.x != 0.0 {
                    entries.push((k, g, v.x));
                }
            }
            e[g] = Vector3::zeros();
        }
        Ok(LoadPoints { g: Weights::new(n, ng, &entries)?, n })
    }

    /// The ring centroids `¼ Σ ring vertices` (where the UVLM applies its panel forces).
    pub fn ring_centroids(l: &Lattice) -> Result<LoadPoints, MappingError> {
        Self::probe(l, |l, f| {
            let r = l.ring_field(f);
            (0..l.ns)
                .flat_map(|j| (0..l.nc).map(move |i| (i, j)))
                .map(|(i, j)| 0.25 * (r[l.gi(i, j)] + r[l.gi(i, j + 1)] + r[l.gi(i + 1, j + 1)] + r[l.gi(i + 1, j)]))
                .collect()
        })
    }

    /// The collocation points (where the quasi-steady model evaluates velocities and applies its forces).
    pub fn collocation(l: &Lattice) -> Result<LoadPoints, MappingError> {
        Self::probe(l, |l, f| l.colloc_field(f))
    }

    /// Number of load points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// A grid field interpolated to the load points.
    pub fn at_points(&self, grid_field: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        Weights::apply(&self.g.fwd, grid_field)
    }

    /// Point forces spread to the grid points with the transpose weights.
    pub fn to_grid(&self, point_forces: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        Weights::apply(&self.g.rev, point_forces)
    }
}

/// Mapping plus load points: nodal motion → load-point motion and load-point forces → nodal forces.
#[derive(Debug, Clone)]
pub struct Interface {
    /// Structure ↔ grid.
    pub mapping: Mapping,
    /// Grid ↔ load points.
    pub points: LoadPoints,
}

impl Interface {
    /// Load-point values of a nodal field.
    pub fn nodal_to_points(&self, nodal: &[f64]) -> Vec<Vector3<f64>> {
        self.points.at_points(&self.mapping.to_grid(nodal))
    }

    /// Nodal forces (global vector) of load-point forces: `(G H)ᵀ F`.
    pub fn forces_to_nodes(&self, point_forces: &[Vector3<f64>]) -> Vec<f64> {
        self.mapping.to_nodes(&self.points.to_grid(point_forces))
    }
}
