//! Drag of a flat plate translating normal to itself, UVLM with separation at all four edges.
//!
//! Published measurements (BENCHMARKS.md): steady square plate at 90 deg C_D ≈ 1.17, 2-D plate ≈ 1.98;
//! revolving/flapping wings at 90 deg C_D ≈ 3.4 (Dickinson, Lehmann & Sane 1999 fit, the paper's value).
//! An inviscid UVLM of an impulsively started plate has no steady state (the shed sheets keep rolling up),
//! so this is a report, not a pass/fail test: C_D(s) at s = Ut/c = 2, 4, 6 is printed and recorded in
//! validation/fluid.md; the default test only checks that it is positive and finite.

use flapfsi::fluid::lattice::{Edge, Lattice};
use flapfsi::fluid::uvlm::{Pose, StepInput, Uvlm, UvlmConfig};
use nalgebra::Vector3;

fn plate_drag(ar: f64, ns: usize, nc: usize, steps_per_chord: usize, chords: usize) -> Vec<(f64, f64)> {
    let lat = Lattice::rectangular(ar, 1.0, ns, nc, 0.0).unwrap();
    let dt = 1.0 / steps_per_chord as f64;
    let mut cfg = UvlmConfig::all_free_edges(1.0, dt);
    cfg.shedding.push(Edge::Root);
    cfg.core_radius = 0.5 / nc as f64;
    cfg.bound_core_for_wake = 1.0 / nc as f64;
    let mut u = Uvlm::new(lat, cfg).unwrap();
    let v = Vector3::new(0.0, 0.0, 1.0);
    let gv = vec![v; u.lattice.grid.len()];
    let mut out = Vec::new();
    for k in 1..=steps_per_chord * chords {
        let t = k as f64 * dt;
        let pose = Pose { rot: nalgebra::Matrix3::identity(), trans: v * t };
        let f = u.step(&StepInput { t, pose, grid_velocity: &gv, moment_point: Vector3::zeros() }).unwrap().force;
        out.push((t, -f.z / (0.5 * ar)));
    }
    out
}

#[test]
fn square_plate_normal_drag_is_reported() {
    let h = plate_drag(1.0, 8, 8, 8, 6);
    for s in [1usize, 2, 4, 6] {
        let cd = h[s * 8 - 1].1;
        println!("square plate, 8 x 8, s = {s}: C_D = {cd:.3} (steady measurement 1.17)");
        assert!(cd.is_finite() && cd > 0.0);
    }
}

#[test]
#[ignore]
fn plate_normal_drag_study() {
    for (ar, ns, nc) in [(1.0, 12, 12), (2.5, 20, 8), (6.0, 36, 6)] {
        let h = plate_drag(ar, ns, nc, 8, 8);
        let row: Vec<String> = [1usize, 2, 4, 6, 8].iter().map(|s| format!("s={s}: {:.3}", h[s * 8 - 1].1)).collect();
        println!("AR {ar} ({ns} x {nc}): {}", row.join(", "));
    }
}
