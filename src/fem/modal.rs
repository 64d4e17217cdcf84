//! Modal analysis: the lowest eigenpairs of `K φ = ω² M φ` about the undeformed state.
//!
//! # Method
//! `K` is the condensed linear stiffness (tangent at `u = 0`), `M` the consistent mass, both on the free
//! DOFs (root clamped by elimination). Shift-invert Lanczos in the `M` inner product: with
//! `A = (K − σM)⁻¹ M`, whose eigenvalues `θ = 1/(ω² − σ)` are largest for the modes nearest the shift,
//! the Krylov basis `Q` is built with full re-orthogonalisation (twice, classical Gram–Schmidt) so that
//! `QᵀMQ = I` holds to round-off; the Ritz pairs of the tridiagonal `T` are accepted when the residual
//! estimate `|β_m s_{m,i}| ≤ tol·|θ_i|`. One sparse factorization serves the whole solve.
//!
//! # Mode classification
//! On the `tip_edge` nodes: a mode whose in-plane (x, y) tip motion exceeds its out-of-plane motion is
//! *in-plane*; otherwise `w(x) ≈ a + b x` is fitted along the chord and the mode is *torsion* when the
//! twist part `|b|·c/2` exceeds the heave part `|a|`, else *bending*.

use super::assembly::{spmv, Assembler, AssemblyError};
use super::hex8::Formulation;
use super::linsolve::{SolveError, SparseSolver};
use super::material::Material;
use super::mesh::{Mesh, MeshError};
use nalgebra::{DMatrix, SymmetricEigen};
use thiserror::Error;

/// Modal-analysis failures.
#[derive(Debug, Error)]
pub enum ModalError {
    /// Mesh problem (e.g. no root set).
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// Assembly problem.
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    /// Linear solver problem.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// Invalid request.
    #[error("invalid modal request: {0}")]
    Request(String),
    /// Lanczos did not converge the requested modes.
    #[error("Lanczos converged only {converged} of {requested} modes in {steps} steps")]
    NoConvergence {
        /// Modes converged.
        converged: usize,
        /// Modes requested.
        requested: usize,
        /// Steps taken.
        steps: usize,
    },
}

/// The character of a mode seen at the wing tip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeClass {
    /// Out-of-plane motion, uniform along the tip chord.
    Bending,
    /// Out-of-plane motion, antisymmetric along the tip chord.
    Torsion,
    /// Motion in the wing plane.
    InPlane,
}

/// Options of the modal solve.
#[derive(Debug, Clone, Copy)]
pub struct ModalOptions {
    /// Element formulation.
    pub formulation: Formulation,
    /// Shift σ (rad²/s²); 0 targets the lowest modes and keeps `K − σM` positive definite.
    pub shift: f64,
    /// Relative residual tolerance of the Ritz values.
    pub tol: f64,
    /// Maximum Lanczos steps (0: automatic).
    pub max_steps: usize,
}

impl Default for ModalOptions {
    fn default() -> Self {
        Self { formulation: Formulation::Enhanced, shift: 0.0, tol: 1e-12, max_steps: 0 }
    }
}

/// Result of a modal solve.
#[derive(Debug, Clone)]
pub struct ModalResult {
    /// Natural frequencies (Hz), ascending.
    pub frequencies_hz: Vec<f64>,
    /// Mode shapes as global displacement vectors (length `3·n_nodes`, zero on clamped DOFs),
    /// mass-normalised (`φᵀ M φ = 1`).
    pub modes: Vec<Vec<f64>>,
    /// Classification of each mode.
    pub classes: Vec<ModeClass>,
    /// Lanczos steps taken (work counter).
    pub lanczos_steps: usize,
}

/// Lowest `n_modes` modes of `mesh` with all DOFs of `clamped_nodes` fixed (default options).
pub fn solve(mesh: &Mesh, material: &dyn Material, clamped_nodes: &[usize], n_modes: usize) -> Result<ModalResult, ModalError> {
    solve_with(mesh, material, clamped_nodes, n_modes, &ModalOptions::default())
}

/// As [`solve`] with explicit options.
pub fn solve_with(
    mesh: &Mesh,
    material: &dyn Material,
    clamped_nodes: &[usize],
    n_modes: usize,
    opts: &ModalOptions,
) -> Result<ModalResult, ModalError> {
    if n_modes == 0 {
        return Err(ModalError::Request("n_modes must be at least 1".into()));
    }
    if clamped_nodes.is_empty() {
        return Err(ModalError::Mesh(MeshError::MissingSet("root".into())));
    }
    mesh.validate()?;
    if let Some(&bad) = clamped_nodes.iter().find(|&&n| n >= mesh.n_nodes()) {
        return Err(ModalError::Request(format!("clamped node {bad} does not exist ({} nodes)", mesh.n_nodes())));
    }
    let mask = mesh.clamp_mask(clamped_nodes);
    let mut asm = Assembler::new(mesh, &mask, opts.formulation)?;
    let n = asm.dofs.n_free();
    if n_modes > n {
        return Err(ModalError::Request(format!("{n_modes} modes requested but only {n} free DOFs")));
    }
    asm.evaluate(mesh, material, &vec![0.0; mesh.n_dofs()])?;
    let mut k = asm.tangent();
    let m = asm.mass(mesh, material.density())?;
    if opts.shift != 0.0 {
        let (kv, mv) = (k.val_mut(), m.val());
        for (a, b) in kv.iter_mut().zip(mv) {
            *a -= opts.shift * b;
        }
    }
    let mut solver = SparseSolver::new(asm.pattern());
    solver.factor(&k, true)?;
    let (lams, vecs, steps) = lanczos(&m, |x| solver.solve_in_place(x), n, n_modes, opts)?;
    let mut frequencies_hz = Vec::with_capacity(n_modes);
    let mut modes = Vec::with_capacity(n_modes);
    let mut classes = Vec::with_capacity(n_modes);
    for (lam, v) in lams.into_iter().zip(vecs) {
        let w2 = lam + opts.shift;
        frequencies_hz.push(w2.max(0.0).sqrt() / (2.0 * std::f64::consts::PI));
        let mut full = vec![0.0; mesh.n_dofs()];
        asm.dofs.scatter_add(&v, &mut full);
        classes.push(classify(mesh, &full));
        modes.push(full);
    }
    Ok(ModalResult { frequencies_hz, modes, classes, lanczos_steps: steps })
}

/// Eigenvalues, free-DOF eigenvectors and the number of Lanczos steps.
type EigenPairs = (Vec<f64>, Vec<Vec<f64>>, usize);

/// Shift-invert Lanczos with full re-orthogonalisation. `solve` applies `(K − σM)⁻¹` in place.
/// Returns the eigenvalues `λ = ω² − σ` (ascending) and `M`-normalised vectors.
fn lanczos(
    m: &faer::sparse::SparseColMat<usize, f64>,
    mut solve: impl FnMut(&mut [f64]) -> Result<(), SolveError>,
    n: usize,
    n_modes: usize,
    opts: &ModalOptions,
) -> Result<EigenPairs, ModalError> {
    let max_steps = if opts.max_steps > 0 { opts.max_steps } else { (6 * n_modes + 60).max(100) }.min(n);
    let mut q: Vec<Vec<f64>> = Vec::with_capacity(max_steps);
    let mut mq: Vec<Vec<f64>> = Vec::with_capacity(max_steps);
    let mut alpha = Vec::with_capacity(max_steps);
    let mut beta: Vec<f64> = Vec::with_capacity(max_steps);
    // deterministic start vector, pushed through the operator once to filter high modes
    let mut r: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * ((i as f64) * 0.7548776662).sin()).collect();
    let mut tmp = vec![0.0; n];
    spmv(m, &r, &mut tmp);
    r.copy_from_slice(&tmp);
    solve(&mut r)?;
    let mut mr = vec![0.0; n];
    spmv(m, &r, &mut mr);
    let mut b = dot(&r, &mr).sqrt();
    let mut result = None;
    for j in 0..max_steps {
        if !(b > 0.0) || !b.is_finite() {
            break;
        }
        let qj: Vec<f64> = r.iter().map(|v| v / b).collect();
        let mqj: Vec<f64> = mr.iter().map(|v| v / b).collect();
        // w = A q_j = (K − σM)⁻¹ M q_j
        let mut w = mqj.clone();
        solve(&mut w)?;
        let a = dot(&w, &mqj);
        q.push(qj);
        mq.push(mqj);
        alpha.push(a);
        // full re-orthogonalisation against all basis vectors (twice)
        for _ in 0..2 {
            for (qi, mqi) in q.iter().zip(&mq) {
                let c = dot(&w, mqi);
                w.iter_mut().zip(qi).for_each(|(x, y)| *x -= c * y);
            }
        }
        spmv(m, &w, &mut mr);
        b = dot(&w, &mr).max(0.0).sqrt();
        r = w;
        beta.push(b);
        let steps = j + 1;
        if steps >= n_modes {
            let t = tridiag(&alpha, &beta[..steps - 1]);
            let eig = SymmetricEigen::new(t);
            let mut order: Vec<usize> = (0..steps).collect();
            order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
            let ok = order[..n_modes].iter().all(|&i| {
                let th = eig.eigenvalues[i];
                (b * eig.eigenvectors[(steps - 1, i)]).abs() <= opts.tol * th.abs()
            });
            if ok || steps == max_steps || steps == n || !(b > 0.0) {
                let converged = order[..n_modes]
                    .iter()
                    .filter(|&&i| (b * eig.eigenvectors[(steps - 1, i)]).abs() <= opts.tol.max(1e-8) * eig.eigenvalues[i].abs())
                    .count();
                if !ok && converged < n_modes {
                    return Err(ModalError::NoConvergence { converged, requested: n_modes, steps });
                }
                let mut lams = Vec::new();
                let mut vecs = Vec::new();
                for &i in order[..n_modes].iter() {
                    let th = eig.eigenvalues[i];
                    lams.push(1.0 / th);
                    let mut v = vec![0.0; n];
                    for (kq, qk) in q.iter().enumerate() {
                        let s = eig.eigenvectors[(kq, i)];
                        v.iter_mut().zip(qk).for_each(|(x, y)| *x += s * y);
                    }
                    spmv(m, &v, &mut tmp);
                    let nm = dot(&v, &tmp).sqrt();
                    // sign convention: the largest component positive
                    let big = v.iter().fold(0.0f64, |acc, &x| if x.abs() > acc.abs() { x } else { acc });
                    let s = if big < 0.0 { -1.0 / nm } else { 1.0 / nm };
                    v.iter_mut().for_each(|x| *x *= s);
                    vecs.push(v);
                }
                result = Some((lams, vecs, steps));
                break;
            }
        }
    }
    let (lams, vecs, steps) = result.ok_or(ModalError::NoConvergence { converged: 0, requested: n_modes, steps: q.len() })?;
    // ascending eigenvalues
    let mut idx: Vec<usize> = (0..lams.len()).collect();
    idx.sort_by(|&x, &y| lams[x].total_cmp(&lams[y]));
    Ok((idx.iter().map(|&i| lams[i]).collect(), idx.iter().map(|&i| vecs[i].clone()).collect(), steps))
}

fn tridiag(a: &[f64], b: &[f64]) -> DMatrix<f64> {
    let n = a.len();
    let mut t = DMatrix::zeros(n, n);
    for i in 0..n {
        t[(i, i)] = a[i];
        if i + 1 < n {
            t[(i, i + 1)] = b[i];
            t[(i + 1, i)] = b[i];
        }
    }
    t
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Classifies a mode (global displacement vector) from its motion on the `tip_edge` nodes.
pub fn classify(mesh: &Mesh, mode: &[f64]) -> ModeClass {
    let Some(edge) = mesh.node_sets.get("tip_edge").filter(|s| !s.is_empty()) else {
        return ModeClass::Bending;
    };
    let (mut inplane, mut outplane) = (0.0, 0.0);
    let (mut sx, mut sxx, mut sw, mut sxw) = (0.0, 0.0, 0.0, 0.0);
    let (mut xmin, mut xmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let nn = edge.len() as f64;
    for &i in edge {
        let (ux, uy, uz) = (mode[3 * i], mode[3 * i + 1], mode[3 * i + 2]);
        inplane += ux * ux + uy * uy;
        outplane += uz * uz;
        let x = mesh.nodes[i][0];
        xmin = xmin.min(x);
        xmax = xmax.max(x);
        sx += x;
        sxx += x * x;
        sw += uz;
        sxw += x * uz;
    }
    if inplane > outplane {
        return ModeClass::InPlane;
    }
    let den = nn * sxx - sx * sx;
    let slope = if den.abs() > 0.0 { (nn * sxw - sx * sw) / den } else { 0.0 };
    let xm = sx / nn;
    let heave = sw / nn + slope * (0.5 * (xmin + xmax) - xm); // value at mid-chord of the edge
    if slope.abs() * 0.5 * (xmax - xmin) > heave.abs() {
        ModeClass::Torsion
    } else {
        ModeClass::Bending
    }
}
