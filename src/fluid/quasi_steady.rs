//! The quasi-steady panel model: the paper's drag law per panel plus a 3-D potential-flow added mass.
//!
//! **Drag** (paper eq. 2.10 applied per panel): f_k = −½ ρ C_D A_k v_k |v_k| along n_k, with v_k the
//! normal velocity of panel k's collocation point.
//!
//! **Added mass.** For a thin plate moving normal to itself in still fluid, the potential is a doublet sheet
//! of strength μ = Γ (vortex rings = constant-doublet panels) satisfying no-penetration at the collocation
//! points, A Γ = v_n (A the ring influence matrix, no wake). The impulse is I = ρ Σ Γ_k S_k = −ρ Σ Γ_k A_k n_k,
//! so the normal force on panel k from normal accelerations a is f_k = −Σ_l M_kl a_l with
//!
//! M = −ρ diag(A_k) A⁻¹,
//!
//! the full 3-D added-mass operator (not strip theory): a rigid translation gives m_a = Σ_kl M_kl, a rigid
//! rotation about the root axis I_a = Σ_kl y_k M_kl y_l.
//!
//! **Edge correction.** With the rings on the panel edges the doublet sheet reaches the plate's edge with
//! full strength, while the exact μ vanishes there like √distance: the added mass is overstated by an
//! error that decays only like 1/n. Insetting the ring lattice by a quarter panel at every free edge (Hough's
//! correction of lifting-surface lattices, applied here to both chordwise and both spanwise edges) removes
//! that first-order error: see `tests/fluid_added_mass.rs` and `validation/fluid.md` for the convergence.

use super::biot_savart::ring as ring_velocity;
use super::lattice::Lattice;
use faer::linalg::solvers::Solve;
use faer::Mat;
use nalgebra::Vector3;
use rayon::prelude::*;

/// The inset applied at every free edge for the added-mass solve (fraction of the end panel).
pub const EDGE_INSET: f64 = 0.25;

/// Builds the added-mass lattice for a rectangular plate: rings on the panel edges, inset by a quarter
/// panel at all four edges.
pub fn added_mass_lattice(grid: Vec<Vector3<f64>>, ns: usize, nc: usize) -> Result<Lattice, super::lattice::LatticeError> {
    Lattice::from_grid(grid, ns, nc, 0.0)?.with_chord_inset(EDGE_INSET, EDGE_INSET)?.with_span_inset(EDGE_INSET, EDGE_INSET)
}

/// The per-panel added-mass operator M (kg) of a lattice: normal force f_k = −Σ_l M_kl a_l.
#[derive(Debug, Clone)]
pub struct AddedMass {
    pub n: usize,
    /// Row-major n × n.
    pub m: Vec<f64>,
}

impl AddedMass {
    /// Computes M = −ρ diag(A) A⁻¹ for the lattice (body frame; invariant under rigid motion).
    pub fn new(l: &Lattice, density: f64) -> AddedMass {
        crate::numeric::sequential_dense_linear_algebra();
        let n = l.n();
        let rings: Vec<[Vector3<f64>; 4]> = (0..l.ns).flat_map(|j| (0..l.nc).map(move |i| (i, j))).map(|(i, j)| l.ring(i, j)).collect();
        let rows: Vec<Vec<f64>> = (0..n)
            .into_par_iter()
            .map(|k| rings.iter().map(|r| ring_velocity(&l.colloc[k], r, 0.0).dot(&l.normals[k])).collect())
            .collect();
        let a = Mat::from_fn(n, n, |i, j| rows[i][j]);
        let inv = a.partial_piv_lu().solve(&Mat::<f64>::identity(n, n));
        let mut m = vec![0.0; n * n];
        for k in 0..n {
            for j in 0..n {
                m[k * n + j] = -density * l.areas[k] * inv[(k, j)];
            }
        }
        AddedMass { n, m }
    }

    /// φᵀ M φ: the generalised added mass of a normal-velocity shape φ (per panel).
    pub fn generalised(&self, phi: &[f64]) -> f64 {
        let n = self.n;
        (0..n).map(|k| phi[k] * (0..n).map(|j| self.m[k * n + j] * phi[j]).sum::<f64>()).sum()
    }

    /// Normal added-mass forces per panel for normal accelerations `a` (fixed summation order).
    pub fn forces(&self, a: &[f64]) -> Vec<f64> {
        let n = self.n;
        (0..n).map(|k| -(0..n).map(|j| self.m[k * n + j] * a[j]).sum::<f64>()).collect()
    }
}

/// The quasi-steady panel model on a lattice.
#[derive(Debug, Clone)]
pub struct QuasiSteady {
    pub lattice: Lattice,
    pub added_mass: AddedMass,
    pub density: f64,
    pub drag_coefficient: f64,
}

/// Per-panel normal loads of the quasi-steady model.
#[derive(Debug, Clone)]
pub struct QsLoads {
    /// Drag part, N (along +n).
    pub drag: Vec<f64>,
    /// Added-mass part, N (along +n).
    pub added_mass: Vec<f64>,
}

impl QuasiSteady {
    /// The model on a lattice built with [`added_mass_lattice`].
    pub fn new(lattice: Lattice, density: f64, drag_coefficient: f64) -> QuasiSteady {
        let added_mass = AddedMass::new(&lattice, density);
        QuasiSteady { lattice, added_mass, density, drag_coefficient }
    }

    /// Loads for normal velocities `v` and normal accelerations `a` of the collocation points.
    pub fn loads(&self, v: &[f64], a: &[f64]) -> QsLoads {
        let drag = v.iter().zip(&self.lattice.areas).map(|(v, ar)| -0.5 * self.density * self.drag_coefficient * ar * v * v.abs()).collect();
        QsLoads { drag, added_mass: self.added_mass.forces(a) }
    }
}
