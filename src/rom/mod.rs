//! The reduced-order model: deformable blade element theory with assumed modes (paper Sec. 2a).
//!
//! - [`beam`]: closed-form Euler–Bernoulli cantilever modes, mass-normalised;
//! - [`quadrature`]: Gauss–Legendre rules on the span;
//! - [`integrals`]: the modal constants (lambda, Gamma, Psi, tau, mu, Southwell S) with root offset;
//! - [`drag`]: the drag projections in the `local`, `exact` and `global` variants;
//! - [`fe_modes`], [`fe_surface`]: the same constants from the finite-element model's modes
//!   (`rom.mode_source = "fe"`): volume integrals with the consistent mass matrix, drag and strip
//!   added mass over the upper face;
//! - [`model`]: the modal equations and their force terms (with the paper's typos corrected);
//! - [`integrate`]: the sub-stepped RK4 integrator at the case's output step;
//! - [`run`] here: one case end to end, with the physics read-out of Sec. 5.

// Index loops mirror the index notation of the modal equations.
#![allow(clippy::needless_range_loop)]

pub mod beam;
pub mod drag;
pub mod fe_modes;
pub mod fe_surface;
pub mod fixed;
pub mod integrals;
pub mod integrate;
pub mod model;
pub mod quadrature;

use crate::case::Case;
use crate::post::tip::{analyse, TipAnalysis};
use integrate::{simulate, Record, RunOptions, Trajectory};
use model::{DbetModel, FORCE_NAMES};
use serde::Serialize;
use std::collections::BTreeMap;

/// Errors of a ROM run.
#[derive(Debug, thiserror::Error)]
pub enum RomError {
    #[error(transparent)]
    Model(#[from] model::ModelError),
    #[error(transparent)]
    Run(#[from] integrate::RunError),
    #[error("the tip history could not be analysed: {0}")]
    Fit(#[from] crate::post::fourier::FitError),
}

/// The ratios and scaling groups the paper discusses in Sec. 5, for one run.
#[derive(Debug, Clone, Serialize)]
pub struct Physics {
    /// Peak rigid-body drag over peak inertial force (Sec. 5a).
    pub drag_to_inertia: f64,
    /// Its scaling group alpha_0 rho_f L / rho_s (eq. 5.1).
    pub drag_to_inertia_group: f64,
    /// Peak rigid-body drag over peak aerodynamic damping (Sec. 5b).
    pub drag_to_damping: f64,
    /// Its scaling group alpha_0 / beta (eq. 5.3).
    pub drag_to_damping_group: f64,
    /// Peak rigid-body drag over peak rigid-body added mass (Sec. 5c).
    pub drag_to_added_mass: f64,
    /// Its scaling group alpha_0 L / b (eq. 5.4).
    pub drag_to_added_mass_group: f64,
    /// beta = peak tip deflection / length.
    pub beta: f64,
    /// mu_11 and its scaling group b rho_f / rho_s (eq. 5.6).
    pub mu: f64,
    pub mu_group: f64,
    /// First natural frequency in air, eq. 5.5: f_1 / sqrt(1 + mu_11), Hz.
    pub effective_frequency_hz: f64,
    /// Flap-to-natural frequency ratios, in vacuo and in air.
    pub frequency_ratio: f64,
    pub frequency_ratio_in_air: f64,
    /// Peak aerodynamic damping over peak structural damping (zero structural damping: infinite,
    /// reported as null).
    pub aero_to_structural_damping: Option<f64>,
}

/// One ROM run: model, trajectory and analysis.
#[derive(Debug, Clone)]
pub struct RomRun {
    pub model: DbetModel,
    pub trajectory: Trajectory,
    pub tip: TipAnalysis,
    /// Peak |term| over the last beat, per mode, in modal units.
    pub force_peaks_modal: Vec<BTreeMap<String, f64>>,
    /// Mode-1 peaks divided by phi_1(L): the tip load doing the same modal work, N.
    pub force_peaks_tip_n: BTreeMap<String, f64>,
    pub peak_normal_force_n: f64,
    pub peak_root_moment_nm: f64,
    pub physics: Option<Physics>,
    pub wall_time_s: f64,
}

/// The run options a case implies.
pub fn run_options(case: &Case, record: Record) -> RunOptions {
    RunOptions {
        time_step: case.rom.time_step,
        beats: case.run.beats,
        auto_extend: case.run.auto_extend,
        max_beats: case.run.max_beats,
        steady_tolerance: case.run.steady_tolerance,
        start_at_rest: case.run.initial_state == crate::case::InitialState::Rest,
        record,
    }
}

/// Runs the ROM on a validated case.
pub fn run(case: &Case, record: Record) -> Result<RomRun, RomError> {
    let start = std::time::Instant::now();
    let model = DbetModel::from_case(case)?;
    let opt = run_options(case, record);
    let trajectory = simulate(&model, &opt)?;
    let tip = analyse(&trajectory.tip, &model.kinematics, trajectory.beats, opt.steady_tolerance)?;
    let wall_time_s = start.elapsed().as_secs_f64();
    let mut r = RomRun {
        model,
        trajectory,
        tip,
        force_peaks_modal: Vec::new(),
        force_peaks_tip_n: BTreeMap::new(),
        peak_normal_force_n: f64::NAN,
        peak_root_moment_nm: f64::NAN,
        physics: None,
        wall_time_s,
    };
    if record == Record::Full {
        r.read_out(case);
    }
    Ok(r)
}

impl RomRun {
    /// Peaks of the force terms and loads over the last beat, and the Sec. 5 read-out.
    fn read_out(&mut self, case: &Case) {
        let period = self.model.kinematics.period();
        let range = self.trajectory.tip.beat_range(period, self.tip.beat);
        let n = self.model.n;
        let peak = |f: &dyn Fn(usize) -> f64| range.clone().map(f).fold(0.0f64, |m, v| m.max(v.abs()));
        self.force_peaks_modal = (0..n)
            .map(|k| {
                FORCE_NAMES
                    .iter()
                    .enumerate()
                    .map(|(i, name)| (name.to_string(), peak(&|s| self.trajectory.terms[s][k].values[i])))
                    .collect()
            })
            .collect();
        let tip1 = self.model.integrals.tip[0];
        self.force_peaks_tip_n = self.force_peaks_modal[0]
            .iter()
            .map(|(k, v)| (k.clone(), v / tip1.abs()))
            .collect();
        self.peak_normal_force_n = peak(&|s| self.trajectory.normal_force[s]);
        self.peak_root_moment_nm = peak(&|s| self.trajectory.root_moment[s]);

        let f = &self.force_peaks_modal[0];
        let ratio = |a: &str, b: &str| f[a] / f[b];
        let w = &case.wing;
        let alpha0 = self.model.kinematics.peak_amplitude();
        let rho_s = w.surface_density();
        let beta = self.tip.peak_m / w.length;
        let mu = self.model.integrals.mu[0] * if self.model.added_mass { 1.0 } else { 0.0 };
        let f1 = self.model.natural_frequencies_hz()[0];
        let f_eff = f1 / (1.0 + mu).sqrt();
        let flap = self.model.kinematics.frequency();
        self.physics = Some(Physics {
            drag_to_inertia: ratio("rigid_body_drag", "inertial"),
            drag_to_inertia_group: alpha0 * case.fluid.density * w.length / rho_s,
            drag_to_damping: ratio("rigid_body_drag", "aerodynamic_damping"),
            drag_to_damping_group: alpha0 / beta,
            drag_to_added_mass: ratio("rigid_body_drag", "rigid_body_added_mass"),
            drag_to_added_mass_group: alpha0 * w.length / w.chord,
            beta,
            mu,
            mu_group: w.chord * case.fluid.density / rho_s,
            effective_frequency_hz: f_eff,
            frequency_ratio: flap / f1,
            frequency_ratio_in_air: flap / f_eff,
            aero_to_structural_damping: {
                let s = f["structural_damping"];
                (s > 0.0).then(|| f["aerodynamic_damping"] / s)
            },
        });
    }
}
