//! Nonlinear statics: Newton–Raphson with load stepping, line search and step cut-back.
//!
//! Convergence: relative residual `|R| / max(|λ f_ext|, |reactions|) ≤ tolerance`, or a Newton
//! correction below `displacement_tolerance` of the increment's displacement once the residual is below
//! 1e-4 of `max(|λ f_ext|, |reactions|, |R₀|, |diag(K) Δu₀|)` (R₀, Δu₀: the increment's first residual
//! and predicted displacement). The second test serves very thin structures, whose residual has a
//! round-off floor ~eps·cond(K) above `tolerance`, and prescribed motions without load, whose exact
//! solution has neither loads nor reactions to measure the residual against.
//!
//! # Problem
//! Find `u` with `u = λ ū` on the prescribed DOFs such that `R(u, λ) = f_int(u) − λ f_ext(u) = 0` for
//! `λ = 1/n, 2/n, …, 1` (n load steps). `f_int` is the assembled condensed internal force of
//! [`super::hex8`]. External loads ([`Load`]):
//!
//! ```text
//!   pressure (dead):      f_a = −p ∫ N_a (∂X/∂s × ∂X/∂t) ds dt          (reference normal and area)
//!   pressure (follower):  f_a = −p ∫ N_a (∂x/∂s × ∂x/∂t) ds dt,         x = X + u (current normal)
//!                         ∂f_a/∂x_b = −p ∫ N_a [ −N_b,s [x_t]× + N_b,t [x_s]× ] ds dt
//!   point force on a node, and an edge load (force per unit length) lumped by tributary length
//! ```
//! with p > 0 pushing against the face's outward normal. The Newton matrix is
//! `K = K_int − λ ∂f_ext/∂u`; the follower part makes it unsymmetric, so LU is used then, Cholesky
//! otherwise (LU as a fall-back past limit points). Each Newton correction is scaled by a backtracking
//! line search on the residual norm; a load step that does not converge is cut in half (up to
//! `max_cutbacks` times).

use super::assembly::{Assembler, AssemblyError, PRESCRIBED};
use super::hex8::{self, ElemMat, Enhanced, Formulation, FACES};
use super::linsolve::{SolveError, SparseSolver};
use super::material::Material;
use super::mesh::{Mesh, MeshError};
use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

/// Static-analysis failures.
#[derive(Debug, Error)]
pub enum StaticError {
    /// Mesh problem (missing set, bad element).
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// Assembly or element failure.
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    /// Linear solver failure.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A load refers to something that does not exist.
    #[error("load {index}: {reason}")]
    BadLoad {
        /// Index of the load in [`StaticLoad::loads`].
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// Newton failed even after the allowed cut-backs.
    #[error("Newton did not converge at load factor {load_factor:.4} (residual {residual:.3e} after {iterations} iterations, {cutbacks} cut-backs)")]
    NoConvergence {
        /// Load factor of the failing increment.
        load_factor: f64,
        /// Last relative residual.
        residual: f64,
        /// Iterations in the last attempt.
        iterations: usize,
        /// Cut-backs used.
        cutbacks: usize,
    },
}

/// One external load (applied proportionally to the load factor).
#[derive(Debug, Clone, PartialEq)]
pub enum Load {
    /// Uniform pressure (Pa) on a named face set, pushing against the outward normal when positive.
    Pressure {
        /// Face set name (e.g. `upper`).
        face_set: String,
        /// Pressure (Pa).
        pressure: f64,
        /// Follow the deformed surface (true) or keep the reference normal and area (false).
        follower: bool,
    },
    /// Dead force (N) on one node.
    Point {
        /// Node index.
        node: usize,
        /// Force vector (N).
        force: [f64; 3],
    },
    /// Dead force per unit length (N/m) along a straight edge given by a node set, lumped to the nodes
    /// by tributary length along the edge (nodes at the same station share equally).
    Edge {
        /// Node set name (e.g. `tip_edge` or `tip`).
        node_set: String,
        /// Force per unit length (N/m).
        force_per_length: [f64; 3],
    },
}

/// Boundary conditions and loads of a static analysis.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StaticLoad {
    /// Nodes with all three displacements prescribed: zero, or the rigid root rotation below.
    pub clamped_nodes: Vec<usize>,
    /// Rigid rotation (rad) of the clamped nodes about the x axis through the origin (the flapping axis of
    /// CONTRACT.md), applied along the load path as `u = (R_x(λ·root_rotation) − I) X`; 0 clamps them.
    pub root_rotation: f64,
    /// Further prescribed DOFs `(3·node + component, value at λ = 1)`.
    pub prescribed: Vec<(usize, f64)>,
    /// External loads.
    pub loads: Vec<Load>,
}

impl StaticLoad {
    /// The contract's `flapfsi static` case: root clamped, uniform pressure on the upper (+z) surface
    /// pushing towards −z, dead or follower.
    pub fn wing_pressure(mesh: &Mesh, pressure: f64, follower: bool) -> Result<Self, MeshError> {
        let root = mesh.node_set("root")?.to_vec();
        if mesh.face_sets.get("upper").is_none_or(|s| s.is_empty()) {
            return Err(MeshError::MissingSet("upper (faces)".into()));
        }
        Ok(Self {
            clamped_nodes: root,
            root_rotation: 0.0,
            prescribed: Vec::new(),
            loads: vec![Load::Pressure { face_set: "upper".into(), pressure, follower }],
        })
    }
}

/// Solver options.
#[derive(Debug, Clone, Copy)]
pub struct StaticOptions {
    /// Element formulation.
    pub formulation: Formulation,
    /// Relative residual tolerance (residual over the external + reaction force norm).
    pub tolerance: f64,
    /// Second convergence test, for very thin structures whose residual stalls at a round-off floor
    /// above `tolerance`: converged when the last Newton correction is below this fraction of the
    /// increment's displacement (max norms).
    pub displacement_tolerance: f64,
    /// Newton iterations per increment before a cut-back.
    pub max_iterations: usize,
    /// Allowed halvings of a load increment.
    pub max_cutbacks: usize,
    /// Safeguarding line search (see the module notes).
    pub line_search: bool,
    /// Predict each increment by moving the free nodes rigidly with the best-fit rotation and translation
    /// (Kabsch) of the fully prescribed nodes' increment, instead of the linear coupling-stiffness
    /// predictor. For a driven root (large prescribed rotations) this removes the spurious stretching of
    /// a linearised rotation.
    pub rigid_predictor: bool,
}

impl Default for StaticOptions {
    fn default() -> Self {
        Self {
            formulation: Formulation::Enhanced,
            tolerance: 1e-9,
            displacement_tolerance: 1e-10,
            max_iterations: 30,
            max_cutbacks: 8,
            line_search: true,
            rigid_predictor: false,
        }
    }
}

/// The record of one converged increment.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// Load factor λ reached.
    pub load_factor: f64,
    /// Newton iterations used.
    pub iterations: usize,
    /// Relative residual after each iteration (the first entry is the predictor's).
    pub residuals: Vec<f64>,
    /// z displacement of the tip mid-chord mid-surface point (m) in the body frame (CONTRACT.md:
    /// `[R_x(α)ᵀ (X + u)]_z − X_z`, α the root rotation reached; inertial when the root is clamped), if
    /// the mesh has a `tip_mid` set.
    pub tip_deflection: f64,
    /// y displacement of that point (m), body frame.
    pub tip_pull_in: f64,
}

/// Result of a static analysis.
#[derive(Debug, Clone)]
pub struct StaticResult {
    /// Final global displacement (3·n_nodes).
    pub u: Vec<f64>,
    /// Final element enhanced parameters (for stress output).
    pub alpha: Vec<Enhanced>,
    /// Signed z displacement of the tip mid-chord mid-surface point (m), body frame (see
    /// [`StepRecord::tip_deflection`]).
    pub tip_deflection: f64,
    /// Its y displacement (m, body frame; negative when the tip is pulled in towards the root).
    pub tip_pull_in: f64,
    /// Converged increments.
    pub history: Vec<StepRecord>,
    /// Cut-backs used in total.
    pub cutbacks: usize,
    /// Numeric factorizations done (work counter).
    pub factorizations: usize,
}

/// Body-frame displacement `R_x(α)ᵀ (X + u) − X` of the mean of a node set.
fn tip_body(mesh: &Mesh, nodes: &[usize], u: &[f64], alpha: f64) -> [f64; 3] {
    let d = mean_displacement(nodes, u);
    let k = nodes.len().max(1) as f64;
    let x0: [f64; 3] = std::array::from_fn(|i| nodes.iter().map(|&n| mesh.nodes[n][i]).sum::<f64>() / k);
    let x = [x0[0] + d[0], x0[1] + d[1], x0[2] + d[2]];
    let (c, s) = (alpha.cos(), alpha.sin());
    [x[0] - x0[0], c * x[1] + s * x[2] - x0[1], -s * x[1] + c * x[2] - x0[2]]
}

/// Average displacement of a node set.
pub fn mean_displacement(nodes: &[usize], u: &[f64]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for &n in nodes {
        for i in 0..3 {
            m[i] += u[3 * n + i];
        }
    }
    let k = nodes.len().max(1) as f64;
    m.map(|v| v / k)
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

/// Precomputed external-load data.
struct Ext {
    /// dead nodal forces at λ = 1 (global)
    dead: Vec<f64>,
    /// follower faces `(element, face, pressure)`
    follower: Vec<(usize, usize, f64)>,
}

fn face_pressure(
    x: &[[f64; 3]; 4],
    p: f64,
    f: &mut [[f64; 3]; 4],
    k: Option<&mut [[Matrix3<f64>; 4]; 4]>,
) {
    const G: f64 = 0.577_350_269_189_625_8;
    const ST: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    let mut kk = [[Matrix3::zeros(); 4]; 4];
    for g in ST {
        let (s, t) = (g[0] * G, g[1] * G);
        let n: [f64; 4] = std::array::from_fn(|a| 0.25 * (1.0 + ST[a][0] * s) * (1.0 + ST[a][1] * t));
        let ns: [f64; 4] = std::array::from_fn(|a| 0.25 * ST[a][0] * (1.0 + ST[a][1] * t));
        let nt: [f64; 4] = std::array::from_fn(|a| 0.25 * ST[a][1] * (1.0 + ST[a][0] * s));
        let mut xs = Vector3::zeros();
        let mut xt = Vector3::zeros();
        for a in 0..4 {
            let xa = Vector3::from(x[a]);
            xs += xa * ns[a];
            xt += xa * nt[a];
        }
        let nrm = xs.cross(&xt);
        for a in 0..4 {
            for i in 0..3 {
                f[a][i] -= p * n[a] * nrm[i];
            }
        }
        let (sxs, sxt) = (skew(&xs), skew(&xt));
        for a in 0..4 {
            for b in 0..4 {
                kk[a][b] -= (sxt * (-ns[b]) + sxs * nt[b]) * (p * n[a]);
            }
        }
    }
    if let Some(k) = k {
        *k = kk;
    }
}

fn build_ext(mesh: &Mesh, load: &StaticLoad) -> Result<Ext, StaticError> {
    let mut dead = vec![0.0; mesh.n_dofs()];
    let mut follower = Vec::new();
    for (index, l) in load.loads.iter().enumerate() {
        let bad = |reason: String| StaticError::BadLoad { index, reason };
        match l {
            Load::Pressure { face_set, pressure, follower: fol } => {
                let faces = mesh.face_sets.get(face_set).filter(|s| !s.is_empty()).ok_or_else(|| bad(format!("no face set named '{face_set}'")))?;
                if !pressure.is_finite() {
                    return Err(bad(format!("pressure {pressure} is not finite")));
                }
                for &(e, f) in faces {
                    if e >= mesh.elements.len() || f >= 6 {
                        return Err(bad(format!("face ({e}, {f}) does not exist")));
                    }
                    if *fol {
                        follower.push((e, f, *pressure));
                    } else {
                        let c = mesh.elements[e];
                        let x: [[f64; 3]; 4] = std::array::from_fn(|a| mesh.nodes[c[FACES[f][a]]]);
                        let mut fa = [[0.0; 3]; 4];
                        face_pressure(&x, *pressure, &mut fa, None);
                        for a in 0..4 {
                            for i in 0..3 {
                                dead[3 * c[FACES[f][a]] + i] += fa[a][i];
                            }
                        }
                    }
                }
            }
            Load::Point { node, force } => {
                if *node >= mesh.n_nodes() {
                    return Err(bad(format!("node {node} does not exist ({} nodes)", mesh.n_nodes())));
                }
                for i in 0..3 {
                    dead[3 * node + i] += force[i];
                }
            }
            Load::Edge { node_set, force_per_length } => {
                let nodes = mesh.node_sets.get(node_set).filter(|s| !s.is_empty()).ok_or_else(|| bad(format!("no node set named '{node_set}'")))?;
                // station coordinate: the direction of largest extent of the set
                let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
                for &n in nodes {
                    for i in 0..3 {
                        lo[i] = lo[i].min(mesh.nodes[n][i]);
                        hi[i] = hi[i].max(mesh.nodes[n][i]);
                    }
                }
                let axis = (0..3).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
                let len = hi[axis] - lo[axis];
                if !(len > 0.0) {
                    return Err(bad(format!("node set '{node_set}' has no length")));
                }
                let tol = 1e-9 * len;
                let mut st: Vec<f64> = nodes.iter().map(|&n| mesh.nodes[n][axis]).collect();
                st.sort_by(|a, b| a.total_cmp(b));
                st.dedup_by(|a, b| (*a - *b).abs() <= tol);
                for &n in nodes {
                    let s = mesh.nodes[n][axis];
                    let k = st.iter().position(|v| (v - s).abs() <= tol).unwrap_or(0);
                    let left = if k > 0 { 0.5 * (st[k] - st[k - 1]) } else { 0.0 };
                    let right = if k + 1 < st.len() { 0.5 * (st[k + 1] - st[k]) } else { 0.0 };
                    let share = nodes.iter().filter(|&&m| (mesh.nodes[m][axis] - s).abs() <= tol).count() as f64;
                    for i in 0..3 {
                        dead[3 * n + i] += force_per_length[i] * (left + right) / share;
                    }
                }
            }
        }
    }
    Ok(Ext { dead, follower })
}

/// External force at `u` for unit load factor and, if `kvals` is given, the follower-load stiffness
/// `−λ ∂f_ext/∂u` added into that value array of the assembler's pattern.
fn external(mesh: &Mesh, asm: &Assembler, ext: &Ext, u: &[f64], lambda: f64, kvals: Option<&mut [f64]>) -> Vec<f64> {
    let mut f = ext.dead.clone();
    let mut kvals = kvals;
    for &(e, face, p) in &ext.follower {
        let c = mesh.elements[e];
        let x: [[f64; 3]; 4] = std::array::from_fn(|a| {
            let n = c[FACES[face][a]];
            [mesh.nodes[n][0] + u[3 * n], mesh.nodes[n][1] + u[3 * n + 1], mesh.nodes[n][2] + u[3 * n + 2]]
        });
        let mut fa = [[0.0; 3]; 4];
        let mut ka = [[Matrix3::zeros(); 4]; 4];
        face_pressure(&x, p, &mut fa, Some(&mut ka));
        for a in 0..4 {
            for i in 0..3 {
                f[3 * c[FACES[face][a]] + i] += fa[a][i];
            }
        }
        if let Some(kv) = kvals.as_deref_mut() {
            let mut k = ElemMat::zeros();
            for a in 0..4 {
                for b in 0..4 {
                    let (la, lb) = (FACES[face][a], FACES[face][b]);
                    k.fixed_view_mut::<3, 3>(3 * la, 3 * lb).copy_from(&(ka[a][b] * (-lambda)));
                }
            }
            asm.scatter_element(e, &k, kv);
        }
    }
    f
}

/// Best-fit rigid motion (Kabsch) of the nodes whose three DOFs are all prescribed, from the current
/// positions to those after the increment `du_p`: returns (old centroid, new centroid, rotation), or
/// `None` with fewer than three such nodes.
fn rigid_fit(mesh: &Mesh, eq: &[usize], u: &[f64], du_p: &[f64]) -> Option<(Vector3<f64>, Vector3<f64>, Matrix3<f64>)> {
    let nodes: Vec<usize> = (0..mesh.n_nodes()).filter(|&n| (0..3).all(|i| eq[3 * n + i] == PRESCRIBED)).collect();
    if nodes.len() < 3 {
        return None;
    }
    let pos = |n: usize, extra: bool| {
        let mut x = Vector3::from(mesh.nodes[n]) + Vector3::new(u[3 * n], u[3 * n + 1], u[3 * n + 2]);
        if extra {
            x += Vector3::new(du_p[3 * n], du_p[3 * n + 1], du_p[3 * n + 2]);
        }
        x
    };
    let k = nodes.len() as f64;
    let c_old = nodes.iter().map(|&n| pos(n, false)).sum::<Vector3<f64>>() / k;
    let c_new = nodes.iter().map(|&n| pos(n, true)).sum::<Vector3<f64>>() / k;
    let mut h = Matrix3::zeros();
    for &n in &nodes {
        h += (pos(n, false) - c_old) * (pos(n, true) - c_new).transpose();
    }
    let svd = h.svd(true, true);
    let (uu, vt) = (svd.u?, svd.v_t?);
    let v = vt.transpose();
    let d = (v * uu.transpose()).determinant().signum();
    let rot = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * uu.transpose();
    Some((c_old, c_new, rot))
}

/// Validates the mesh and the clamped node indices before anything indexes with them.
fn check_nodes(mesh: &Mesh, load: &StaticLoad) -> Result<(), StaticError> {
    mesh.validate()?;
    if let Some(&bad) = load.clamped_nodes.iter().find(|&&n| n >= mesh.n_nodes()) {
        return Err(StaticError::BadLoad { index: 0, reason: format!("clamped node {bad} does not exist ({} nodes)", mesh.n_nodes()) });
    }
    Ok(())
}

fn norm(v: impl Iterator<Item = f64>) -> f64 {
    v.map(|x| x * x).sum::<f64>().sqrt()
}

/// Runs the nonlinear static analysis in `steps` equal load increments.
pub fn solve(
    mesh: &Mesh,
    material: &dyn Material,
    load: &StaticLoad,
    steps: usize,
    options: &StaticOptions,
) -> Result<StaticResult, StaticError> {
    let steps = steps.max(1);
    check_nodes(mesh, load)?;
    let mut mask = mesh.clamp_mask(&load.clamped_nodes);
    for (k, &(d, v)) in load.prescribed.iter().enumerate() {
        if d >= mesh.n_dofs() || !v.is_finite() {
            return Err(StaticError::BadLoad { index: k, reason: format!("prescribed DOF {d} = {v} is invalid") });
        }
        mask[d] = true;
    }
    if !load.root_rotation.is_finite() {
        return Err(StaticError::BadLoad { index: 0, reason: format!("root rotation {} is not finite", load.root_rotation) });
    }
    // prescribed values along the load path
    let prescribed_at = |lam: f64| -> Vec<f64> {
        let mut v = vec![0.0; mesh.n_dofs()];
        if load.root_rotation != 0.0 {
            let (c, s) = ((lam * load.root_rotation).cos(), (lam * load.root_rotation).sin());
            for &n in &load.clamped_nodes {
                let x = mesh.nodes[n];
                v[3 * n + 1] = c * x[1] - s * x[2] - x[1];
                v[3 * n + 2] = s * x[1] + c * x[2] - x[2];
            }
        }
        for &(d, val) in &load.prescribed {
            v[d] = lam * val;
        }
        v
    };
    let ext = build_ext(mesh, load)?;
    let has_follower = !ext.follower.is_empty();
    let mut asm = Assembler::new(mesh, &mask, options.formulation)?;
    let mut solver = SparseSolver::new(asm.pattern());
    let n = asm.dofs.n_free();
    let tip_mid = mesh.node_sets.get("tip_mid").cloned().unwrap_or_default();

    let mut u = vec![0.0; mesh.n_dofs()];
    let mut lambda = 0.0;
    let mut dl = 1.0 / steps as f64;
    let mut history = Vec::new();
    let mut cutbacks = 0;
    let eq = asm.dofs.eq.clone();
    let mut last_increment: Option<(Vec<f64>, f64)> = None;
    let diag_pos: Vec<usize> = {
        let sym = asm.pattern();
        (0..n)
            .map(|j| {
                let rows = &sym.row_idx()[sym.col_ptr()[j]..sym.col_ptr()[j + 1]];
                sym.col_ptr()[j] + rows.binary_search(&j).unwrap_or(0)
            })
            .collect()
    };

    // residual on the free DOFs and its reference scale at (u, λ) — needs an evaluated assembler
    // residual R = f_int − λ f_ext on the free DOFs and its reference scale (the larger of the external
    // force and reaction norms) at the last evaluated state; with `kfol`, the follower-load stiffness
    // −λ ∂f_ext/∂u is added into that value array
    let residual = |asm: &Assembler, u: &[f64], lam: f64, kfol: Option<&mut [f64]>| -> (Vec<f64>, f64) {
        let fi = asm.internal_force(mesh);
        let fe = external(mesh, asm, &ext, u, lam, kfol);
        let mut r = vec![0.0; n];
        let mut reac = 0.0;
        for d in 0..mesh.n_dofs() {
            if eq[d] == PRESCRIBED {
                reac += (fi[d] - lam * fe[d]).powi(2);
            } else {
                r[eq[d]] = fi[d] - lam * fe[d];
            }
        }
        let scale = norm(asm.dofs.free.iter().map(|&d| lam * fe[d])).max(reac.sqrt()).max(f64::MIN_POSITIVE);
        (r, scale)
    };

    while lambda < 1.0 - 1e-12 {
        let lam_new = (lambda + dl).min(1.0);
        let u_start = u.clone();
        // secant predictor: extrapolate the free DOFs along the last converged increment (not with the
        // rigid predictor, which replaces it)
        if let Some((u_prev, dl_prev)) = last_increment.as_ref().filter(|_| !options.rigid_predictor) {
            let ratio = (lam_new - lambda) / dl_prev;
            for &d in &asm.dofs.free {
                u[d] += ratio * (u_start[d] - u_prev[d]);
            }
            if asm.evaluate(mesh, material, &u).is_err() {
                u.copy_from_slice(&u_start);
            }
        }
        // predictor: move the prescribed DOFs, and correct the free ones with the coupling stiffness
        let mut predictor = || -> Result<(), StaticError> {
            asm.evaluate(mesh, material, &u)?;
            let (p_old, p_new) = (prescribed_at(lambda), prescribed_at(lam_new));
            let mut du_p = vec![0.0; mesh.n_dofs()];
            for d in 0..mesh.n_dofs() {
                if eq[d] == PRESCRIBED {
                    du_p[d] = p_new[d] - p_old[d];
                }
            }
            if options.rigid_predictor && du_p.iter().any(|v| *v != 0.0) {
                if let Some((c_old, c_new, rot)) = rigid_fit(mesh, &eq, &u, &du_p) {
                    for node in 0..mesh.n_nodes() {
                        let x_old = Vector3::from(mesh.nodes[node]) + Vector3::new(u[3 * node], u[3 * node + 1], u[3 * node + 2]);
                        let x_new = c_new + rot * (x_old - c_old);
                        for i in 0..3 {
                            let d = 3 * node + i;
                            u[d] = if eq[d] == PRESCRIBED { u[d] + du_p[d] } else { x_new[i] - mesh.nodes[node][i] };
                        }
                    }
                    asm.evaluate(mesh, material, &u)?;
                    return Ok(());
                }
            }
            if du_p.iter().any(|v| *v != 0.0) {
                let mut kv = asm.tangent_values();
                let _ = external(mesh, &asm, &ext, &u, lambda, Some(&mut kv));
                let k = faer::sparse::SparseColMat::new(asm.pattern().clone(), kv);
                solver.factor(&k, !has_follower)?;
                let mut rhs: Vec<f64> = asm.prescribed_coupling(mesh, &du_p).iter().map(|v| -v).collect();
                solver.solve_in_place(&mut rhs)?;
                for d in 0..mesh.n_dofs() {
                    if eq[d] == PRESCRIBED {
                        u[d] += du_p[d];
                    } else {
                        u[d] += rhs[eq[d]];
                    }
                }
                asm.evaluate(mesh, material, &u)?;
            }
            Ok(())
        };
        let predicted = predictor();
        let mut residuals = Vec::new();
        let mut converged = false;
        let mut it = 0;
        let mut failure: Option<StaticError> = predicted.err();
        let mut r0_abs = 0.0;
        while failure.is_none() {
            let mut kv = asm.tangent_values();
            let (r, scale) = residual(&asm, &u, lam_new, if has_follower { Some(&mut kv) } else { None });
            // reference: external force or reactions, or the increment's first residual when both vanish
            // (e.g. a prescribed rigid motion, whose exact solution has no reactions at all)
            let r_abs = norm(r.iter().copied());
            if it == 0 {
                // |R₀| and the force of the predicted increment, |diag(K) Δu|: when the predictor is
                // exact (a rigid root motion) R₀ is round-off and only the latter is a usable scale
                let f_inc = norm(asm.dofs.free.iter().enumerate().map(|(i, &d)| kv[diag_pos[i]] * (u[d] - u_start[d])));
                r0_abs = r_abs.max(f_inc);
            }
            let rn = r_abs / scale;
            // the correction test below is only trusted once the residual is small against a scale that
            // never vanishes
            let rn_gate = r_abs / scale.max(r0_abs);
            residuals.push(rn);
            if !rn.is_finite() {
                failure = Some(StaticError::NoConvergence { load_factor: lam_new, residual: rn, iterations: it, cutbacks });
                break;
            }
            if rn <= options.tolerance {
                converged = true;
                break;
            }
            if it >= options.max_iterations {
                break;
            }
            it += 1;
            let k = faer::sparse::SparseColMat::new(asm.pattern().clone(), kv);
            if let Err(e) = solver.factor(&k, !has_follower) {
                failure = Some(e.into());
                break;
            }
            let mut du: Vec<f64> = r.iter().map(|v| -v).collect();
            solver.solve_in_place(&mut du)?;
            // Safeguarding line search. A full Newton step is accepted unless it inverts an element, gives a
            // non-finite residual, or raises the residual norm by more than `LS_GROWTH`; then the step is
            // moved to the root of the secant of g(s) = du · R(u + s du) through (0, g(0) < 0) and (s, g(s)),
            // clamped to [0.1 s, 0.5 s], or halved. A stricter Armijo-type rule was tried and rejected: in a
            // thin solid the first step of an increment stretches the thickness fibres by θ²/2, so the
            // residual norm jumps although the step is good, and cutting it multiplies the iterations by 3–5.
            const LS_GROWTH: f64 = 1e6;
            let u0 = u.clone();
            let g0: f64 = du.iter().zip(&r).map(|(a, b)| a * b).sum();
            let mut s = 1.0;
            let mut ok_step = false;
            for _ in 0..if options.line_search { 8 } else { 1 } {
                for (i, &d) in asm.dofs.free.iter().enumerate() {
                    u[d] = u0[d] + s * du[i];
                }
                if asm.evaluate(mesh, material, &u).is_err() {
                    s *= 0.5;
                    continue;
                }
                let (rt, sc) = residual(&asm, &u, lam_new, None);
                let rtn = norm(rt.iter().copied()) / sc;
                if rtn.is_finite() && (!options.line_search || rtn <= LS_GROWTH * rn) {
                    ok_step = true;
                    break;
                }
                let gs: f64 = du.iter().zip(&rt).map(|(a, b)| a * b).sum();
                s = if gs.is_finite() && gs > 0.0 && g0 < 0.0 { (s * g0 / (g0 - gs)).clamp(0.1 * s, 0.5 * s) } else { 0.5 * s };
            }
            if !ok_step {
                failure = Some(StaticError::NoConvergence { load_factor: lam_new, residual: rn, iterations: it, cutbacks });
                break;
            }
            let step = s * du.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let inc = asm.dofs.free.iter().fold(0.0f64, |m, &d| m.max((u[d] - u_start[d]).abs()));
            if step <= options.displacement_tolerance * inc && rn_gate < 1e-4 {
                let (rt, sc) = residual(&asm, &u, lam_new, None);
                residuals.push(norm(rt.iter().copied()) / sc);
                converged = true;
                break;
            }
        }
        // a failed factorization or element evaluation is treated like non-convergence: cut back
        if converged {
            last_increment = Some((u_start.clone(), lam_new - lambda));
            lambda = lam_new;
            let tip = tip_body(mesh, &tip_mid, &u, lambda * load.root_rotation);
            history.push(StepRecord { load_factor: lambda, iterations: it, residuals, tip_deflection: tip[2], tip_pull_in: tip[1] });
            // grow the increment back towards the nominal one after a cut-back
            dl = (dl * 2.0).min(1.0 / steps as f64);
        } else {
            if cutbacks >= options.max_cutbacks {
                return Err(failure.unwrap_or(StaticError::NoConvergence {
                    load_factor: lam_new,
                    residual: *residuals.last().unwrap_or(&f64::NAN),
                    iterations: it,
                    cutbacks,
                }));
            }
            cutbacks += 1;
            u = u_start;
            last_increment = None;
            asm.reset_state();
            dl *= 0.5;
        }
    }
    let tip = tip_body(mesh, &tip_mid, &u, load.root_rotation);
    let alpha = (0..mesh.elements.len()).map(|e| *asm.alpha(e)).collect();
    Ok(StaticResult { u, alpha, tip_deflection: tip[2], tip_pull_in: tip[1], history, cutbacks, factorizations: solver.n_factorizations })
}

/// Cauchy stress (Voigt, Pa) at each element centroid of a solved state.
pub fn element_stresses(
    mesh: &Mesh,
    material: &dyn Material,
    formulation: Formulation,
    u: &[f64],
    alpha: &[Enhanced],
) -> Result<Vec<[f64; 6]>, StaticError> {
    let mut out = Vec::with_capacity(mesh.elements.len());
    for (e, c) in mesh.elements.iter().enumerate() {
        let ue: [[f64; 3]; 8] = std::array::from_fn(|a| [u[3 * c[a]], u[3 * c[a] + 1], u[3 * c[a] + 2]]);
        let s = hex8::cauchy_stress_centroid(&mesh.element_coords(e), &ue, &alpha[e], material, formulation)
            .map_err(|source| AssemblyError::Element { element: e, source })?;
        out.push([s[0], s[1], s[2], s[3], s[4], s[5]]);
    }
    Ok(out)
}

/// Linear (small-displacement) static solution `K(0) u = f_ext` with the dead loads of `load` and its
/// prescribed values; follower pressures are taken with their reference normal. For the classical
/// linear benchmarks (MacNeal–Harder).
pub fn solve_linear(mesh: &Mesh, material: &dyn Material, load: &StaticLoad, formulation: Formulation) -> Result<Vec<f64>, StaticError> {
    check_nodes(mesh, load)?;
    let mut mask = mesh.clamp_mask(&load.clamped_nodes);
    let mut ubar = vec![0.0; mesh.n_dofs()];
    for (k, &(d, v)) in load.prescribed.iter().enumerate() {
        if d >= mesh.n_dofs() || !v.is_finite() {
            return Err(StaticError::BadLoad { index: k, reason: format!("prescribed DOF {d} = {v} is invalid") });
        }
        mask[d] = true;
        ubar[d] = v;
    }
    let mut dead_load = load.clone();
    for l in dead_load.loads.iter_mut() {
        if let Load::Pressure { follower, .. } = l {
            *follower = false;
        }
    }
    let ext = build_ext(mesh, &dead_load)?;
    let mut asm = Assembler::new(mesh, &mask, formulation)?;
    asm.evaluate(mesh, material, &vec![0.0; mesh.n_dofs()])?;
    let k = asm.tangent();
    let coupling = asm.prescribed_coupling(mesh, &ubar);
    let mut rhs: Vec<f64> = asm.dofs.free.iter().enumerate().map(|(i, &d)| ext.dead[d] - coupling[i]).collect();
    let mut solver = SparseSolver::new(asm.pattern());
    solver.factor_spd(&k)?;
    solver.solve_in_place(&mut rhs)?;
    let mut u = ubar;
    asm.dofs.scatter_add(&rhs, &mut u);
    Ok(u)
}

/// Cauchy stress (Voigt, Pa) at each node: in each element the stresses at the 2×2×2 Gauss points
/// (enhanced part included) are extrapolated trilinearly to the corners (the usual recovery: Gauss
/// points are the accurate stress points), then averaged over the elements sharing the node. Shows the
/// bending stress on one-layer meshes, where the centroid values are membrane only.
pub fn nodal_stresses(
    mesh: &Mesh,
    material: &dyn Material,
    formulation: Formulation,
    u: &[f64],
    alpha: &[Enhanced],
) -> Result<Vec<[f64; 6]>, StaticError> {
    let g = 1.0 / 3f64.sqrt();
    // extrapolation weights N_g(√3 ξ_a): Gauss point g (at ξ_g / √3) to corner a
    let mut w = [[0.0; 8]; 8];
    for a in 0..8 {
        let (n, _) = hex8::shape(hex8::NODE_XI[a].map(|x| x * 3f64.sqrt()));
        w[a] = n;
    }
    let mut sum = vec![[0.0; 6]; mesh.n_nodes()];
    let mut count = vec![0usize; mesh.n_nodes()];
    for (e, c) in mesh.elements.iter().enumerate() {
        let ue: [[f64; 3]; 8] = std::array::from_fn(|a| [u[3 * c[a]], u[3 * c[a] + 1], u[3 * c[a] + 2]]);
        let x0 = mesh.element_coords(e);
        let mut sg = [[0.0; 6]; 8];
        for (k, sk) in sg.iter_mut().enumerate() {
            let s = hex8::cauchy_stress_at(&x0, &ue, &alpha[e], material, formulation, hex8::NODE_XI[k].map(|x| x * g))
                .map_err(|source| AssemblyError::Element { element: e, source })?;
            for i in 0..6 {
                sk[i] = s[i];
            }
        }
        for a in 0..8 {
            for (k, sk) in sg.iter().enumerate() {
                for i in 0..6 {
                    sum[c[a]][i] += w[a][k] * sk[i];
                }
            }
            count[c[a]] += 1;
        }
    }
    Ok(sum.into_iter().zip(count).map(|(s, n)| s.map(|v| v / n.max(1) as f64)).collect())
}
