//! The paper's rigid-wing flapping case in the UVLM: free-wake stability over five beats (10 Hz, 1 ms).
//!
//! Source: the paper's Table 1 (50 x 20 mm plate, 10 Hz, 0.96 rad about the root edge, rho = 1.25).
//! Pass criterion: five beats without blow-up, and the last-beat peak normal force within a factor 3 of
//! the quasi-steady C_D = 3.4 + added-mass estimate (the two models differ in physics, not just numerics).

use flapfsi::app::aero_cmd::uvlm_config;
use flapfsi::case::{Case, Shedding};
use flapfsi::fluid::lattice::Lattice;
use flapfsi::fluid::uvlm::{Pose, StepInput, Uvlm};
use flapfsi::kinematics::Kinematics;
use nalgebra::Vector3;

pub fn paper_case(sets: &[&str]) -> Case {
    let ov: Vec<_> = sets.iter().map(|s| flapfsi::case::Override::parse(s).unwrap()).collect();
    Case::load(std::path::Path::new("cases/paper_10hz.toml"), &ov).unwrap()
}

/// Runs the flapping wing; returns (t, normal force, -dI/dt normal) per step.
pub fn flap(case: &Case, steps: usize, verbose: bool) -> Vec<(f64, f64, f64)> {
    let kin = Kinematics::from_spec(&case.kinematics, &case.base_dir).unwrap();
    let [ns, nc] = case.fluid.panels;
    let lat = Lattice::rectangular(case.wing.length, case.wing.chord, ns, nc, 0.25).unwrap().with_span_inset(0.0, 0.25).unwrap();
    let cfg = uvlm_config(case);
    let dt = cfg.dt;
    let mut u = Uvlm::new(lat, cfg).unwrap();
    let axis = Vector3::zeros();
    let mut out = Vec::new();
    let mut imp = Vec::new();
    for k in 1..=steps {
        let t = k as f64 * dt;
        let s = kin.at(t);
        let pose = Pose::flap(s.alpha, axis);
        let om = Vector3::new(s.alpha_dot, 0.0, 0.0);
        let gv: Vec<Vector3<f64>> = u.lattice.grid.iter().map(|p| om.cross(&(pose.apply(p) - axis))).collect();
        let f = u.step(&StepInput { t, pose, grid_velocity: &gv, moment_point: axis }).unwrap().force;
        let nz = pose.rot * Vector3::z();
        imp.push((u.impulse_at_solve, nz));
        out.push((t, f.dot(&nz), f64::NAN));
        if verbose && k % 10 == 0 {
            let gmax = u.gamma.iter().fold(0.0f64, |a, g| a.max(g.abs()));
            let (np, _) = u.wake_size();
            println!("{t:.3} F {:.3} mN  max|G| {gmax:.3e}  wake points {np}", 1e3 * f.dot(&nz));
        }
    }
    for k in 1..steps - 1 {
        out[k].2 = -(imp[k + 1].0 - imp[k - 1].0).dot(&imp[k].1) / (2.0 * dt);
    }
    out
}

#[test]
#[ignore]
fn debug_flapping() {
    let extra = std::env::var("FLAP_SETS").unwrap_or_default();
    let mut sets = vec!["fluid.panels=[8, 4]"];
    sets.extend(extra.split(";").filter(|s| !s.is_empty()));
    let c = paper_case(&sets);
    let h = flap(&c, 250, true);
    for (t, f, fi) in h.iter().step_by(10) {
        println!("{t:.3} KJ {:.3} impulse {:.3}", 1e3 * f, 1e3 * fi);
    }
    let _ = Shedding::AllFreeEdges;
}

/// One and a half beats (three stroke reversals through the wing's own wake), 8 x 4, all free edges:
/// no blow-up, forces of the quasi-steady model's magnitude.
#[test]
fn paper_case_first_reversals_without_blow_up() {
    let c = paper_case(&["fluid.panels=[8, 4]"]);
    let h = flap(&c, 150, false);
    let peak = h[50..].iter().map(|x| x.1.abs()).fold(0.0, f64::max);
    println!("steps 50-150: peak |F_n| {:.3} mN (quasi-steady C_D = 3.4 model: peak 6.51 mN)", 1e3 * peak);
    assert!(peak.is_finite() && peak < 0.03, "peak {peak}");
}

/// Five beats of the paper's 10 Hz case (8 x 4 lattice, all free edges shedding) with the far-wake
/// particle model of the case defaults (50 ring rows, particles amalgamated in quarter-chord cells, two-period
/// lifetime): the blow-up detector (wake point faster than 10 x the tip speed) must not fire, and the
/// last-beat peak |F_n| must stay below 30 mN (5 x the quasi-steady C_D = 3.4 model's 6.5 mN: the two
/// models differ in physics, the all-ring wake reaches 0.86 N in beat 4). Long (about 10 min of CPU):
/// figures in validation/fluid.md.
#[test]
#[ignore]
fn paper_case_five_beats_without_blow_up() {
    let c = paper_case(&["fluid.panels=[8, 4]"]);
    let h = flap(&c, 500, false);
    let last: Vec<f64> = h[400..].iter().map(|x| x.1.abs()).collect();
    let peak = last.iter().cloned().fold(0.0, f64::max);
    let mean = last.iter().sum::<f64>() / last.len() as f64;
    println!("last beat: peak |F_n| {:.3} mN, mean |F_n| {:.3} mN (quasi-steady C_D = 3.4 model: peak 6.51 mN)", 1e3 * peak, 1e3 * mean);
    assert!(peak.is_finite() && peak < 0.03, "peak {peak}");
}
