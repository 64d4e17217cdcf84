//! Helpers shared by the fluid test files (`mod common;`).
#![allow(dead_code)]

use flapfsi::fluid::lattice::Lattice;
use flapfsi::fluid::uvlm::{steady, Pose, StepInput, Uvlm, UvlmConfig};
use nalgebra::Vector3;

/// An impulsively started flat wing run: per step the reduced time s = 2 U t / c and C_L / C_L,steady
/// (the same lattice's steady lift), the total forces, and the final solver.
pub struct Impulsive {
    pub s: Vec<f64>,
    pub lift_ratio: Vec<f64>,
    pub forces: Vec<Vector3<f64>>,
    pub uvlm: Uvlm,
}

/// Flat wing of chord 1 and span `ar` (ns × nc panels, quarter-panel tip insets) impulsively started at
/// angle `a` with unit speed, trailing-edge shedding, core 1e-3, one chordwise panel per step; `tune`
/// edits the configuration (its time step included).
pub fn impulsive(ar: f64, ns: usize, nc: usize, a: f64, steps: usize, tune: impl Fn(&mut UvlmConfig)) -> Impulsive {
    let lat = Lattice::rectangular(ar, 1.0, ns, nc, 0.25).unwrap().with_span_inset(0.25, 0.25).unwrap();
    let u_rel = Vector3::new(a.cos(), 0.0, a.sin());
    let (_, st) = steady(&lat, u_rel, 1.0, 1e-8, 1e3);
    let lift_dir = Vector3::new(-a.sin(), 0.0, a.cos());
    let cl_steady = st.force.dot(&lift_dir);
    let dt = 1.0 / nc as f64;
    let mut cfg = UvlmConfig::trailing_edge(1.0, dt);
    cfg.core_radius = 1e-3;
    tune(&mut cfg);
    let dt = cfg.dt;
    let mut uvlm = Uvlm::new(lat, cfg).unwrap();
    let gv = vec![-u_rel; uvlm.lattice.grid.len()];
    let (mut s, mut lift_ratio, mut forces) = (Vec::new(), Vec::new(), Vec::new());
    for k in 1..=steps {
        let t = k as f64 * dt;
        let pose = Pose { rot: nalgebra::Matrix3::identity(), trans: -u_rel * t };
        let l = uvlm.step(&StepInput { t, pose, grid_velocity: &gv, moment_point: Vector3::zeros() }).unwrap();
        s.push(2.0 * t);
        lift_ratio.push(l.force.dot(&lift_dir) / cl_steady);
        forces.push(l.force);
    }
    Impulsive { s, lift_ratio, forces, uvlm }
}

/// The Wagner function Φ(s) at s = 1, 2, 4, 10, 20 (exact values, BENCHMARKS.md); NaN elsewhere.
pub fn wagner_exact(s: f64) -> f64 {
    match s as i64 {
        1 => 0.6006,
        2 => 0.6693,
        4 => 0.7580,
        10 => 0.8750,
        20 => 0.9366,
        _ => f64::NAN,
    }
}
