//! The unsteady vortex-lattice method (UVLM) with wake shedding from configurable separating edges.
//!
//! **Formulation** (Katz & Plotkin §13.12, explicit wake shedding). At time t_k the bound ring
//! circulations Γ satisfy no-penetration at every collocation point,
//!
//! Σ_l A_kl Γ_l = −(u_wake(x_k) − v_k) · n_k,   A_kl = u_ring l(x_k; Γ = 1) · n_k,
//!
//! with v_k the caller's kinematic velocity of collocation point k and u_wake the velocity of all wake
//! rings, whose strengths are known. A is evaluated in the body frame; it is invariant under rigid motion,
//! so its dense LU (faer, partial pivoting) is refactorised only when the body-frame shape changes.
//!
//! **Wake.** Each separating edge owns a wake sheet: rows of points, row 0 always on the edge's ring
//! vertices, older rows behind it, and a ring between consecutive rows per edge segment. After the solve,
//! every wake point (row 0 included) is convected with the local velocity of the whole vortex system
//! (free wake, explicit Euler). At the next step a new row 0 is put on the moved edge, and the ring between
//! it and the convected old row 0 receives the edge panel's circulation of the previous step (Kutta
//! condition at the separating edge; Kelvin's theorem holds exactly since everything is closed rings).
//! Which edges shed is configurable: the trailing edge only (conventional wings), or the leading and
//! trailing edges and the tip (the paper's plate, moving normal to itself, separates at all its free edges).
//! The root edge is attached to the drive in the paper's case and does not shed there; a free plate (the
//! drag test) may shed from all four edges.
//!
//! **Wake truncation.** Rows older than `wake_rows` steps are dropped (a far-wake simplification whose effect
//! on the loads is measured in `validation/fluid.md`); by default the whole wake is kept.
//!
//! **Fast sums.** Wake and bound velocities at the collocation points, the segment midpoints and the wake
//! points are evaluated with the Barnes–Hut tree of [`super::tree`] (θ = 0 gives the direct sum).

use super::biot_savart::{ring as ring_velocity, Segment};
use super::lattice::{Edge, Lattice, LatticeError};
use super::loads::{assemble, vector_area, Loads, SegmentLoadInput};
use super::tree::SegmentTree;
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::Mat;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// Errors of the UVLM.
#[derive(Debug, thiserror::Error)]
pub enum UvlmError {
    #[error(transparent)]
    Lattice(#[from] LatticeError),
    #[error("UVLM input at step {step}: {what} has {got} entries, expected {expected}")]
    InputSize { step: usize, what: &'static str, got: usize, expected: usize },
    #[error("UVLM diverged at step {step} (t = {t:.6} s): {what}")]
    Diverged { step: usize, t: f64, what: String },
    #[error("UVLM configuration: {0}")]
    Config(String),
}

/// Rigid placement of the body frame: x_inertial = rot x_body + trans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub rot: Matrix3<f64>,
    pub trans: Vector3<f64>,
}

impl Pose {
    /// The identity.
    pub fn identity() -> Pose {
        Pose { rot: Matrix3::identity(), trans: Vector3::zeros() }
    }
    /// Rotation by `alpha` about the x axis through `axis_point` (body and inertial coincide at alpha = 0).
    pub fn flap(alpha: f64, axis_point: Vector3<f64>) -> Pose {
        let (s, c) = alpha.sin_cos();
        let rot = Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c);
        Pose { rot, trans: axis_point - rot * axis_point }
    }
    /// Maps a body-frame point.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot * p + self.trans
    }
}

/// Settings of the UVLM.
#[derive(Debug, Clone, PartialEq)]
pub struct UvlmConfig {
    /// Fluid density, kg/m^3.
    pub density: f64,
    /// Vatistas core radius, m.
    pub core_radius: f64,
    /// Edges that shed wake.
    pub shedding: Vec<Edge>,
    /// Keep at most this many wake rows (steps) per edge; `None` keeps the whole wake.
    pub wake_rows: Option<usize>,
    /// Barnes–Hut opening angle; 0 = direct sums.
    pub theta: f64,
    /// Time step, s.
    pub dt: f64,
    /// Growth rate of the wake cores' squared radius, m²/s: 4 · 1.25643 · ν · δ (ν kinematic viscosity,
    /// δ eddy-viscosity factor); 0 keeps the cores fixed.
    pub core_growth: f64,
    /// Core radius of the bound segments as seen by the wake points (m): the bound lattice is a
    /// discretised vortex sheet, and closer than about a panel its discrete segments induce velocities the
    /// continuous sheet does not; wake points passing the plate at reversal are otherwise flung off. 0 = the
    /// wake core radius.
    pub bound_core_for_wake: f64,
}

/// Kinematic viscosity of air at 20 °C, m²/s.
pub const NU_AIR: f64 = 1.5e-5;

/// Squire's core-growth rate 4 · 1.25643 · ν · δ for kinematic viscosity `nu` and eddy factor `delta`.
pub fn squire_growth(nu: f64, delta: f64) -> f64 {
    4.0 * 1.25643 * nu * delta
}

impl UvlmConfig {
    /// Trailing-edge shedding (core 1e-4 m, direct sums θ = 0, whole wake, fixed cores).
    pub fn trailing_edge(density: f64, dt: f64) -> UvlmConfig {
        UvlmConfig { density, core_radius: 1e-4, shedding: vec![Edge::Trailing], wake_rows: None, theta: 0.0, dt, core_growth: 0.0, bound_core_for_wake: 0.0 }
    }
    /// All free edges (leading, tip, trailing) shed.
    pub fn all_free_edges(density: f64, dt: f64) -> UvlmConfig {
        UvlmConfig { shedding: vec![Edge::Leading, Edge::Tip, Edge::Trailing], ..UvlmConfig::trailing_edge(density, dt) }
    }
}

/// The wake sheet shed from one edge.
#[derive(Debug, Clone)]
pub struct WakeSheet {
    pub edge: Edge,
    /// Ring-vertex indices of the edge, in chain order.
    chain: Vec<usize>,
    /// Adjacent bound panel and orientation of its edge segment relative to the chain.
    adj: Vec<(usize, f64)>,
    /// Point rows (inertial), row 0 the newest, on the edge.
    pub rows: Vec<Vec<Vector3<f64>>>,
    /// Ring strengths between rows r and r + 1 (vertex order along the chain).
    pub strength: Vec<Vec<f64>>,
}

impl WakeSheet {
    /// Wake rings as (vertices, strength).
    pub fn rings(&self) -> impl Iterator<Item = ([Vector3<f64>; 4], f64)> + '_ {
        self.strength.iter().enumerate().flat_map(move |(r, g)| {
            g.iter().enumerate().map(move |(s, &gs)| ([self.rows[r][s], self.rows[r][s + 1], self.rows[r + 1][s + 1], self.rows[r + 1][s]], gs))
        })
    }

    /// The sheet's vortex segments with net strengths (shared segments merged); the core of a segment of
    /// age τ is (rc0² + g τ)^½ with g = 4 · 1.25643 · ν δ (`core_growth`, Squire's diffusion of a
    /// Lamb–Oseen core; τ = row · dt).
    fn segments(&self, out: &mut Vec<Segment>, rc0: f64, growth: f64, dt: f64) {
        let core = |age_rows: f64| (rc0 * rc0 + growth * age_rows * dt).sqrt();
        let nr = self.rows.len();
        let ns = self.chain.len() - 1;
        let g = |r: isize, s: isize| -> f64 {
            if r < 0 || s < 0 || r as usize >= self.strength.len() || s as usize >= ns {
                0.0
            } else {
                self.strength[r as usize][s as usize]
            }
        };
        for r in 0..nr {
            for s in 0..ns {
                // along row r: ring r's front minus ring r-1's back
                let gam = g(r as isize, s as isize) - g(r as isize - 1, s as isize);
                if gam != 0.0 {
                    out.push(Segment { a: self.rows[r][s], b: self.rows[r][s + 1], gamma: gam, core: core(r as f64) });
                }
            }
            if r + 1 < nr {
                for s in 0..=ns {
                    let gam = g(r as isize, s as isize - 1) - g(r as isize, s as isize);
                    // legs of zero length (a chain node on the rotation axis does not move) induce nothing
                    if gam != 0.0 && self.rows[r][s] != self.rows[r + 1][s] {
                        out.push(Segment { a: self.rows[r][s], b: self.rows[r + 1][s], gamma: gam, core: core(r as f64 + 0.5) });
                    }
                }
            }
        }
    }
}

/// The UVLM state: lattice, factorised influence matrix, circulations, wake and the last loads.
/// `Clone` lets a coupling layer evaluate trial steps on a copy (same wake) before committing one.
#[derive(Clone)]
pub struct Uvlm {
    pub lattice: Lattice,
    pub config: UvlmConfig,
    lu: Option<PartialPivLu<f64>>,
    /// Number of LU factorisations done (for tests: rigid motion needs one).
    pub factorisations: usize,
    pub sheets: Vec<WakeSheet>,
    /// Bound circulations of the last step.
    pub gamma: Vec<f64>,
    /// dΓ/dt of the last step (second-order backward difference from the third step on).
    pub gamma_dot: Vec<f64>,
    /// Bound circulations of the step before the last.
    gamma_prev: Vec<f64>,
    /// Steps taken.
    pub step: usize,
    /// Time of the last step.
    pub t: f64,
    /// Inertial ring vertices of the last step.
    pub rings_inertial: Vec<Vector3<f64>>,
    /// Inertial collocation points and normals of the last step.
    pub colloc_inertial: Vec<Vector3<f64>>,
    pub normals_inertial: Vec<Vector3<f64>>,
    /// Loads of the last step.
    pub loads: Loads,
    /// Vortex impulse at the last solve (before the wake was convected), for the force cross-check.
    pub impulse_at_solve: Vector3<f64>,
    /// Trial mode (fluid–structure coupling iterations): [`Uvlm::step`] stops after the loads, without
    /// convecting the wake (the costly part); the state is then only good for reading the loads and must be
    /// discarded (step a clone, then step the committed state once with the converged motion).
    pub trial: bool,
}

/// What the caller hands the UVLM at each step.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    pub t: f64,
    pub pose: Pose,
    /// Inertial kinematic velocity of every mid-surface grid point (rigid flapping, or the structure's).
    pub grid_velocity: &'a [Vector3<f64>],
    /// Point about which the moment is taken (inertial).
    pub moment_point: Vector3<f64>,
}

/// Influence matrix A_kl = u_ring l(x_k) · n_k of a lattice (body frame), plus optional extra
/// influence of rings tied to panels (steady wake), as (panel, ring, factor).
fn influence(l: &Lattice, rc: f64, extra: &[(usize, [Vector3<f64>; 4], f64)]) -> Mat<f64> {
    let n = l.n();
    let rings: Vec<[Vector3<f64>; 4]> = (0..l.ns).flat_map(|j| (0..l.nc).map(move |i| (i, j))).map(|(i, j)| l.ring(i, j)).collect();
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|k| {
            let x = l.colloc[k];
            let nk = l.normals[k];
            let mut row: Vec<f64> = rings.iter().map(|r| ring_velocity(&x, r, rc).dot(&nk)).collect();
            for (p, r, f) in extra {
                row[*p] += f * ring_velocity(&x, r, rc).dot(&nk);
            }
            row
        })
        .collect();
    Mat::from_fn(n, n, |i, j| rows[i][j])
}

fn solve(lu: &PartialPivLu<f64>, rhs: &[f64]) -> Vec<f64> {
    let b = Mat::from_fn(rhs.len(), 1, |i, _| rhs[i]);
    let x = lu.solve(&b);
    (0..rhs.len()).map(|i| x[(i, 0)]).collect()
}

/// Which edge a ring's segment s (0: leading side, 1: tip side, 2: trailing side, 3: root side) lies on.
fn segment_edge(l: &Lattice, i: usize, j: usize, s: usize) -> Option<Edge> {
    match s {
        0 if i == 0 => Some(Edge::Leading),
        1 if j + 1 == l.ns => Some(Edge::Tip),
        2 if i + 1 == l.nc => Some(Edge::Trailing),
        3 if j == 0 => Some(Edge::Root),
        _ => None,
    }
}

impl Uvlm {
    /// A UVLM on `lattice` (body frame) with `config`.
    pub fn new(lattice: Lattice, config: UvlmConfig) -> Result<Uvlm, UvlmError> {
        if !(config.dt > 0.0) || !config.dt.is_finite() {
            return Err(UvlmError::Config(format!("time step {} must be positive", config.dt)));
        }
        if !(config.core_radius >= 0.0) || !(config.theta >= 0.0 && config.theta < 1.0) || !(config.density >= 0.0) {
            return Err(UvlmError::Config(format!(
                "core radius {} and density {} must be non-negative and theta {} in [0, 1)",
                config.core_radius, config.density, config.theta
            )));
        }
        let n = lattice.n();
        let mut sheets = Vec::new();
        for e in &config.shedding {
            if sheets.iter().any(|s: &WakeSheet| s.edge == *e) {
                continue;
            }
            let (chain, adj) = lattice.edge_chain(*e);
            sheets.push(WakeSheet { edge: *e, chain, adj, rows: Vec::new(), strength: Vec::new() });
        }
        Ok(Uvlm {
            lattice,
            config,
            lu: None,
            factorisations: 0,
            sheets,
            gamma: vec![0.0; n],
            gamma_dot: vec![0.0; n],
            gamma_prev: vec![0.0; n],
            step: 0,
            t: 0.0,
            rings_inertial: Vec::new(),
            colloc_inertial: Vec::new(),
            normals_inertial: Vec::new(),
            loads: Loads::default(),
            impulse_at_solve: Vector3::zeros(),
            trial: false,
        })
    }

    /// Replaces the body-frame mid-surface shape (e.g. the structure's deformed mid-surface in the root
    /// frame); the influence matrix is refactorised at the next step.
    pub fn set_shape(&mut self, grid: Vec<Vector3<f64>>) -> Result<(), UvlmError> {
        self.lattice.set_shape(grid)?;
        self.lu = None;
        Ok(())
    }

    /// All wake segments (inertial, merged net strengths).
    pub fn wake_segments(&self) -> Vec<Segment> {
        let mut out = Vec::new();
        let c = &self.config;
        for s in &self.sheets {
            s.segments(&mut out, c.core_radius, c.core_growth, c.dt);
        }
        out
    }

    /// Number of wake points and wake rings.
    pub fn wake_size(&self) -> (usize, usize) {
        let p = self.sheets.iter().map(|s| s.rows.iter().map(|r| r.len()).sum::<usize>()).sum();
        let r = self.sheets.iter().map(|s| s.strength.iter().map(|g| g.len()).sum::<usize>()).sum();
        (p, r)
    }

    /// The bound rings (inertial, last step) as segments carrying their circulations.
    pub fn bound_segments(&self) -> Vec<Segment> {
        let l = &self.lattice;
        let mut out = Vec::with_capacity(4 * l.n());
        for j in 0..l.ns {
            for i in 0..l.nc {
                let r = self.ring_inertial(i, j);
                let g = self.gamma[l.pi(i, j)];
                for s in 0..4 {
                    out.push(Segment { a: r[s], b: r[(s + 1) % 4], gamma: g, core: 0.0 });
                }
            }
        }
        out
    }

    /// Inertial ring of panel (i, j) at the last step.
    pub fn ring_inertial(&self, i: usize, j: usize) -> [Vector3<f64>; 4] {
        let l = &self.lattice;
        [self.rings_inertial[l.gi(i, j)], self.rings_inertial[l.gi(i, j + 1)], self.rings_inertial[l.gi(i + 1, j + 1)], self.rings_inertial[l.gi(i + 1, j)]]
    }

    /// Vortex impulse I = ρ Σ Γ S over bound and wake rings; the force on the body is −dI/dt.
    pub fn impulse(&self) -> Vector3<f64> {
        let l = &self.lattice;
        let mut i_b = Vector3::zeros();
        for j in 0..l.ns {
            for i in 0..l.nc {
                i_b += self.gamma[l.pi(i, j)] * vector_area(&self.ring_inertial(i, j));
            }
        }
        let mut i_w = Vector3::zeros();
        for s in &self.sheets {
            for (r, g) in s.rings() {
                i_w += g * vector_area(&r);
            }
        }
        self.config.density * (i_b + i_w)
    }

    /// One time step: move the lattice, shed, solve, compute loads, convect the wake. On divergence the
    /// state of the previous step's wake is kept and an error names the step.
    pub fn step(&mut self, input: &StepInput) -> Result<&Loads, UvlmError> {
        let l = &self.lattice;
        let n = l.n();
        let step = self.step + 1;
        let np = l.grid.len();
        if input.grid_velocity.len() != np {
            return Err(UvlmError::InputSize { step, what: "grid velocities", got: input.grid_velocity.len(), expected: np });
        }
        let rc = self.config.core_radius;
        if self.lu.is_none() {
            self.lu = Some(influence(l, rc, &[]).partial_piv_lu());
            self.factorisations += 1;
        }
        let pose = input.pose;
        self.rings_inertial = l.rings.iter().map(|p| pose.apply(p)).collect();
        self.colloc_inertial = l.colloc.iter().map(|p| pose.apply(p)).collect();
        self.normals_inertial = l.normals.iter().map(|v| pose.rot * v).collect();
        let ring_v = l.ring_field(input.grid_velocity);
        let colloc_v = l.colloc_field(input.grid_velocity);

        // shed: a new row 0 on the moved edge, the ring behind it with the previous edge circulation
        for sh in &mut self.sheets {
            let row: Vec<Vector3<f64>> = sh.chain.iter().map(|&g| self.rings_inertial[g]).collect();
            if !sh.rows.is_empty() {
                let g: Vec<f64> = sh.adj.iter().map(|&(p, sign)| -sign * self.gamma[p]).collect();
                sh.rows.insert(0, row);
                sh.strength.insert(0, g);
                if let Some(max) = self.config.wake_rows {
                    sh.strength.truncate(max.max(1));
                    sh.rows.truncate(max.max(1) + 1);
                }
            } else {
                sh.rows.push(row);
            }
        }

        let prof = std::env::var_os("FLAPFSI_PROFILE").is_some();
        let tp = std::time::Instant::now();
        let wake = self.wake_segments();
        let wtree = SegmentTree::build(&wake, self.config.theta, rc);
        let rhs: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|k| -(wtree.velocity(&self.colloc_inertial[k]) - colloc_v[k]).dot(&self.normals_inertial[k]))
            .collect();
        let gamma = solve(self.lu.as_ref().expect("factorised above"), &rhs);
        let t_rhs = tp.elapsed().as_secs_f64();
        if let Some(k) = gamma.iter().position(|g| !g.is_finite()) {
            return Err(UvlmError::Diverged { step, t: input.t, what: format!("circulation of panel {k} is not finite") });
        }
        let dt = self.config.dt;
        self.gamma_dot = if step >= 3 {
            (0..n).map(|k| (3.0 * gamma[k] - 4.0 * self.gamma[k] + self.gamma_prev[k]) / (2.0 * dt)).collect()
        } else {
            gamma.iter().zip(&self.gamma).map(|(a, b)| (a - b) / dt).collect()
        };
        self.gamma_prev = std::mem::replace(&mut self.gamma, gamma);

        // loads
        let mut all = wake;
        all.extend(self.bound_segments());
        let tree = SegmentTree::build(&all, self.config.theta, rc);
        let vel = |x: &Vector3<f64>| tree.velocity(x);
        let nw = all.len() - 4 * n;
        let smooth_tree = (self.config.bound_core_for_wake > rc).then(|| {
            for s in &mut all[nw..] {
                s.core = self.config.bound_core_for_wake;
            }
            SegmentTree::build(&all, self.config.theta, rc)
        });
        let vel_wake = |x: &Vector3<f64>| smooth_tree.as_ref().map_or_else(|| tree.velocity(x), |t| t.velocity(x));
        let l = &self.lattice;
        let mut seg_in: Vec<(usize, Vector3<f64>, Vector3<f64>, Vector3<f64>)> = Vec::with_capacity(4 * n);
        for j in 0..l.ns {
            for i in 0..l.nc {
                let k = l.pi(i, j);
                let ids = [l.gi(i, j), l.gi(i, j + 1), l.gi(i + 1, j + 1), l.gi(i + 1, j)];
                for s in 0..4 {
                    if let Some(e) = segment_edge(l, i, j, s) {
                        if self.config.shedding.contains(&e) {
                            continue;
                        }
                    }
                    let (a, b) = (ids[s], ids[(s + 1) % 4]);
                    let pa = self.rings_inertial[a];
                    let pb = self.rings_inertial[b];
                    seg_in.push((k, pb - pa, 0.5 * (pa + pb), 0.5 * (ring_v[a] + ring_v[b])));
                }
            }
        }
        let segs: Vec<SegmentLoadInput> = seg_in
            .par_iter()
            .map(|&(ring, lv, mid, vs)| SegmentLoadInput { ring, l: lv, mid, v_rel: vel(&mid) - vs })
            .collect();
        let rings: Vec<[Vector3<f64>; 4]> = (0..l.ns).flat_map(|j| (0..l.nc).map(move |i| (i, j))).map(|(i, j)| self.ring_inertial(i, j)).collect();
        let va: Vec<Vector3<f64>> = rings.iter().map(vector_area).collect();
        let cen: Vec<Vector3<f64>> = rings.iter().map(|r| 0.25 * (r[0] + r[1] + r[2] + r[3])).collect();
        self.loads = assemble(
            self.config.density,
            &segs,
            &self.gamma,
            &self.gamma_dot,
            &va,
            &cen,
            &self.normals_inertial,
            &l.areas,
            &input.moment_point,
        );
        if !self.loads.force.iter().all(|v| v.is_finite()) {
            return Err(UvlmError::Diverged { step, t: input.t, what: "the total force is not finite".into() });
        }

        let t_loads = tp.elapsed().as_secs_f64();
        self.impulse_at_solve = self.impulse();
        if self.trial {
            return Ok(&self.loads);
        }
        // convect every wake point with the local velocity
        let pts: Vec<Vector3<f64>> = self.sheets.iter().flat_map(|s| s.rows.iter().flatten().copied()).collect();
        let moved: Vec<Vector3<f64>> = pts.par_iter().map(|p| p + dt * vel_wake(p)).collect();
        let vmax = 1e4;
        if let Some(q) = moved.iter().zip(&pts).position(|(a, b)| !a.iter().all(|v| v.is_finite()) || (a - b).norm() > vmax * dt) {
            return Err(UvlmError::Diverged { step, t: input.t, what: format!("wake point {q} moved faster than {vmax} m/s (wake blow-up)") });
        }
        if prof {
            eprintln!("step {step}: rhs+solve {:.1} ms, loads {:.1} ms, convection {:.1} ms", 1e3 * t_rhs, 1e3 * (t_loads - t_rhs), 1e3 * (tp.elapsed().as_secs_f64() - t_loads));
        }
        let mut it = moved.into_iter();
        for sh in &mut self.sheets {
            for row in &mut sh.rows {
                for p in row.iter_mut() {
                    *p = it.next().expect("same count");
                }
            }
        }
        self.step = step;
        self.t = input.t;
        Ok(&self.loads)
    }
}

/// Steady vortex-lattice solution of a lattice at rest in a uniform stream `u_inf`, with a flat wake
/// from the trailing edge of length `wake_length` along the stream (implicit Kutta condition).
/// Returns the circulations and the loads (Kutta–Joukowski with the full induced velocity; the trailing
/// edge segments, cancelled by the wake, carry no force).
pub fn steady(l: &Lattice, u_inf: Vector3<f64>, density: f64, rc: f64, wake_length: f64) -> (Vec<f64>, Loads) {
    let dir = u_inf.normalize() * wake_length;
    let mut extra = Vec::new();
    for j in 0..l.ns {
        let a = l.rings[l.gi(l.nc, j)];
        let b = l.rings[l.gi(l.nc, j + 1)];
        extra.push((l.pi(l.nc - 1, j), [a, b, b + dir, a + dir], 1.0));
    }
    let a = influence(l, rc, &extra);
    let rhs: Vec<f64> = (0..l.n()).map(|k| -u_inf.dot(&l.normals[k])).collect();
    let gamma = solve(&a.partial_piv_lu(), &rhs);
    let mut all: Vec<Segment> = Vec::new();
    for j in 0..l.ns {
        for i in 0..l.nc {
            let r = l.ring(i, j);
            for s in 0..4 {
                all.push(Segment { a: r[s], b: r[(s + 1) % 4], gamma: gamma[l.pi(i, j)], core: 0.0 });
            }
        }
    }
    for (p, r, _) in &extra {
        for s in 0..4 {
            all.push(Segment { a: r[s], b: r[(s + 1) % 4], gamma: gamma[*p], core: 0.0 });
        }
    }
    let tree = SegmentTree::build(&all, 0.0, rc);
    let mut segs = Vec::new();
    for j in 0..l.ns {
        for i in 0..l.nc {
            let r = l.ring(i, j);
            for s in 0..4 {
                if s == 2 && i + 1 == l.nc {
                    continue;
                }
                let mid = 0.5 * (r[s] + r[(s + 1) % 4]);
                segs.push(SegmentLoadInput { ring: l.pi(i, j), l: r[(s + 1) % 4] - r[s], mid, v_rel: u_inf + tree.velocity(&mid) });
            }
        }
    }
    let rings: Vec<[Vector3<f64>; 4]> = (0..l.ns).flat_map(|j| (0..l.nc).map(move |i| (i, j))).map(|(i, j)| l.ring(i, j)).collect();
    let va: Vec<Vector3<f64>> = rings.iter().map(vector_area).collect();
    let cen: Vec<Vector3<f64>> = rings.iter().map(|r| 0.25 * (r[0] + r[1] + r[2] + r[3])).collect();
    let zeros = vec![0.0; l.n()];
    let loads = assemble(density, &segs, &gamma, &zeros, &va, &cen, &l.normals, &l.areas, &Vector3::zeros());
    (gamma, loads)
}
