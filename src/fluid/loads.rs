//! Loads on the bound lattice: Kutta–Joukowski forces on the bound segments plus the dΓ/dt term.
//!
//! Each ring k (circulation Γ_k, vector area S_k = ½ ∮ r × dl, which is −A_k n_k for the ring orientation
//! of [`super::lattice`]) carries
//!
//! F_k = ρ Γ_k Σ_segments (V_rel(m_s) × l_s)  −  ρ (dΓ_k/dt) S_k,
//!
//! where V_rel = u_induced(m_s) − v_segment is the fluid velocity relative to the segment at its midpoint
//! m_s, with u_induced the velocity of the whole vortex system (bound and wake). The first term is the
//! steady (convective) part of the unsteady Bernoulli pressure jump integrated over the ring, the second
//! is its ∂Γ/∂t part (Katz & Plotkin §13.12; Simpson, Palacios & Murua 2013).
//!
//! Why this form rather than the panel pressure formula Δp = ρ[(U + u_w)·τ_i ∂Γ/∂ξ + (U + u_w)·τ_j ∂Γ/∂η
//! + ∂Γ/∂t]: it uses the *full* local velocity, including the in-plane velocity the bound lattice and the
//! edge wake induce near the edges. For the paper's plate moving normal to itself, that velocity is what
//! produces the edge forces; the pressure formula with the wake-only tangential velocity drops it. It also
//! gives a force *vector* per panel (including in-plane edge-suction components) at no extra cost.
//!
//! Segments on a **shedding edge** carry no Kutta–Joukowski force: the vorticity there is the part shed
//! in the current step (the bound ring's edge segment and the newest wake ring's leading segment coincide
//! with net strength Γ(t_k) − Γ(t_{k−1})), which is free vorticity and force-free.
//!
//! The total force is cross-checked against the rate of change of the vortex impulse,
//! I = ρ Σ_{bound + wake rings} Γ S, F_body = −dI/dt (still air; thin body of zero volume) — see
//! [`super::uvlm::Uvlm::impulse`].

use nalgebra::Vector3;

/// Loads of one time step.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Loads {
    /// Force on each panel (N), inertial frame.
    pub panel_force: Vec<Vector3<f64>>,
    /// Point of application of each panel force (the ring centroid, inertial).
    pub panel_point: Vec<Vector3<f64>>,
    /// Pressure jump (lower minus upper, along +n) per panel, Pa.
    pub pressure: Vec<f64>,
    /// Total force (N), inertial.
    pub force: Vector3<f64>,
    /// Total moment about the reference point (N m), inertial; computed with the exact segment midpoints.
    pub moment: Vector3<f64>,
}

/// One bound segment's geometry and velocities for the force evaluation.
#[derive(Debug, Clone, Copy)]
pub struct SegmentLoadInput {
    pub ring: usize,
    pub l: Vector3<f64>,
    pub mid: Vector3<f64>,
    /// Fluid velocity relative to the segment at its midpoint.
    pub v_rel: Vector3<f64>,
}

/// Assembles the loads from the per-segment inputs (`segs`, shedding-edge segments left out by the caller),
/// the ring circulations and their rates, the rings' vector areas, centroids, normals and panel areas.
#[allow(clippy::too_many_arguments)]
pub fn assemble(
    rho: f64,
    segs: &[SegmentLoadInput],
    gamma: &[f64],
    gamma_dot: &[f64],
    vector_area: &[Vector3<f64>],
    centroid: &[Vector3<f64>],
    normal: &[Vector3<f64>],
    area: &[f64],
    reference: &Vector3<f64>,
) -> Loads {
    let n = gamma.len();
    let mut f = vec![Vector3::zeros(); n];
    let mut moment = Vector3::zeros();
    for s in segs {
        let fs = rho * gamma[s.ring] * s.v_rel.cross(&s.l);
        f[s.ring] += fs;
        moment += (s.mid - reference).cross(&fs);
    }
    for k in 0..n {
        let fu = -rho * gamma_dot[k] * vector_area[k];
        f[k] += fu;
        moment += (centroid[k] - reference).cross(&fu);
    }
    let force = f.iter().fold(Vector3::zeros(), |a, b| a + b);
    let pressure = (0..n).map(|k| f[k].dot(&normal[k]) / area[k]).collect();
    Loads { panel_force: f, panel_point: centroid.to_vec(), pressure, force, moment }
}

/// Vector area ½ Σ p_i × p_{i+1} of a closed quadrilateral.
pub fn vector_area(p: &[Vector3<f64>; 4]) -> Vector3<f64> {
    0.5 * (p[0].cross(&p[1]) + p[1].cross(&p[2]) + p[2].cross(&p[3]) + p[3].cross(&p[0]))
}
