//! Fixed-output-step time integration of the DBET modal equations.
//!
//! Classical RK4, sub-stepped: each output step dt is split into the fewest equal sub-steps h with
//! h * rate <= 0.5, where `rate` bounds the fastest mode, the centrifugal terms and the aerodynamic
//! damping ([`DbetModel::stiffness_rate_bound`]). RK4 is stable for omega h < 2.83 (so plain RK4 at
//! the paper's 1 ms fails from about 450 Hz, this wing's third mode, on); at omega h <= 0.5 its
//! relative period and amplitude errors per step are below (omega h)^4/120 ~ 5e-4 and
//! (omega h)^6/144 ~ 1e-4 for the fastest mode, and orders of magnitude smaller for the first
//! mode that carries the response. The flap kinematics are evaluated at the exact stage times.

use super::beam::MAX_MODES;
use super::model::{DbetModel, ForceTerms};
use crate::post::tip::{beat_change, TipHistory};

/// What to record at every output step besides the tip history.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Record {
    /// Tip history only (sweeps and benchmarks).
    Tip,
    /// Also the fluid loads and every modal force term (single runs).
    Full,
}

/// Options of a run.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    pub time_step: f64,
    pub beats: usize,
    pub auto_extend: bool,
    pub max_beats: usize,
    pub steady_tolerance: f64,
    pub start_at_rest: bool,
    pub record: Record,
}

/// The sampled solution.
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    pub tip: TipHistory,
    /// Body-frame normal force (N) and moment about the rotation axis (N m) of the air.
    pub normal_force: Vec<f64>,
    pub root_moment: Vec<f64>,
    /// Modal force terms of every mode at every step ([step][mode]).
    pub terms: Vec<Vec<ForceTerms>>,
    /// Beats simulated.
    pub beats: usize,
    /// Sub-steps per output step.
    pub substeps: usize,
    /// Change of W_tip between the last two beats, relative to the peak.
    pub steady_change: f64,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("the ROM diverged at step {step} (t = {time:.6} s): the modal state became non-finite")]
    Diverged { step: usize, time: f64 },
}

/// Integrates the model from the case's initial state and records the trajectory.
pub fn simulate(model: &DbetModel, opt: &RunOptions) -> Result<Trajectory, RunError> {
    let qd = model.initial_velocity(opt.start_at_rest);
    simulate_from(model, opt, &[0.0; MAX_MODES][..model.n], &qd[..model.n])
}

/// Integrates the model from modal displacements `q0` and velocities `qd0`.
pub fn simulate_from(model: &DbetModel, opt: &RunOptions, q0: &[f64], qd0: &[f64]) -> Result<Trajectory, RunError> {
    let n = model.n;
    let dt = opt.time_step;
    let period = model.kinematics.period();
    let rate = model.stiffness_rate_bound();
    let substeps = ((dt * rate / 0.5).ceil() as usize).max(1);
    let h = dt / substeps as f64;

    let mut q = [0.0; MAX_MODES];
    let mut qd = [0.0; MAX_MODES];
    q[..n].copy_from_slice(&q0[..n]);
    qd[..n].copy_from_slice(&qd0[..n]);
    let mut out = Trajectory {
        substeps,
        ..Default::default()
    };
    let mut step = 0usize;
    record(model, 0.0, &q, &qd, opt.record, &mut out);

    let mut beats_done = 0;
    let mut target = opt.beats;
    loop {
        // Integrate to the end of beat `target`.
        let t_end = target as f64 * period;
        let last_step = ((t_end / dt) - 1e-9).ceil() as usize;
        while step < last_step {
            let t0 = step as f64 * dt;
            for s in 0..substeps {
                rk4_step(model, t0 + s as f64 * h, h, n, &mut q, &mut qd);
            }
            step += 1;
            if !q[..n].iter().chain(&qd[..n]).all(|v| v.is_finite()) {
                return Err(RunError::Diverged {
                    step,
                    time: step as f64 * dt,
                });
            }
            record(model, step as f64 * dt, &q, &qd, opt.record, &mut out);
        }
        beats_done = beats_done.max(target);
        out.steady_change = beat_change(&out.tip, period, target - 1);
        let steady = out.steady_change.is_finite() && out.steady_change <= opt.steady_tolerance;
        if steady || !opt.auto_extend || target >= opt.max_beats {
            break;
        }
        target += 1;
    }
    out.beats = beats_done;
    Ok(out)
}

#[inline]
fn rk4_step(model: &DbetModel, t: f64, h: f64, n: usize, q: &mut [f64; MAX_MODES], qd: &mut [f64; MAX_MODES]) {
    let kin = &model.kinematics;
    let s0 = kin.at(t);
    let sm = kin.at(t + 0.5 * h);
    let s1 = kin.at(t + h);
    let (mut a1, mut a2, mut a3, mut a4) = ([0.0; MAX_MODES], [0.0; MAX_MODES], [0.0; MAX_MODES], [0.0; MAX_MODES]);
    let (mut qt, mut vt) = ([0.0; MAX_MODES], [0.0; MAX_MODES]);
    model.acceleration(&s0, &q[..n], &qd[..n], &mut a1[..n]);
    for k in 0..n {
        qt[k] = q[k] + 0.5 * h * qd[k];
        vt[k] = qd[k] + 0.5 * h * a1[k];
    }
    let v2 = vt;
    model.acceleration(&sm, &qt[..n], &v2[..n], &mut a2[..n]);
    for k in 0..n {
        qt[k] = q[k] + 0.5 * h * v2[k];
        vt[k] = qd[k] + 0.5 * h * a2[k];
    }
    let v3 = vt;
    model.acceleration(&sm, &qt[..n], &v3[..n], &mut a3[..n]);
    for k in 0..n {
        qt[k] = q[k] + h * v3[k];
        vt[k] = qd[k] + h * a3[k];
    }
    let v4 = vt;
    model.acceleration(&s1, &qt[..n], &v4[..n], &mut a4[..n]);
    for k in 0..n {
        q[k] += h / 6.0 * (qd[k] + 2.0 * v2[k] + 2.0 * v3[k] + v4[k]);
        qd[k] += h / 6.0 * (a1[k] + 2.0 * a2[k] + 2.0 * a3[k] + a4[k]);
    }
}

fn record(model: &DbetModel, t: f64, q: &[f64; MAX_MODES], qd: &[f64; MAX_MODES], what: Record, out: &mut Trajectory) {
    let n = model.n;
    let s = model.kinematics.at(t);
    out.tip.push(t, s.alpha, model.tip_deflection(&q[..n]));
    if what == Record::Full {
        let mut qdd = [0.0; MAX_MODES];
        model.acceleration(&s, &q[..n], &qd[..n], &mut qdd[..n]);
        let (fz, mx) = model.fluid_loads(&s, &q[..n], &qd[..n], &qdd[..n]);
        out.normal_force.push(fz);
        out.root_moment.push(mx);
        out.terms
            .push((0..n).map(|k| model.force_terms(&s, &q[..n], &qd[..n], &qdd[..n], k)).collect());
    }
}
