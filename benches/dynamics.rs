//! Wall time per simulated wingbeat of the in-vacuo FE flapping run (issue 4 item 6; harness = false,
//! `cargo bench --bench dynamics`): the paper's wing at 10 Hz, 0.96 rad, 1 ms steps (100 per beat),
//! HHT(−0.05), rigid-motion start, one beat on the one-layer [40, 16, 1] and on the paper's [40, 16, 4]
//! mesh. Prints seconds per beat, Newton iterations and factorizations per step, and where the time goes.
//! Targets (issue 4): ≤ 1 s per beat on [40, 16, 1], ≤ 5 s on [40, 16, 4] (2 cores).
//! `FLAPFSI_BENCH_MESHES=1` runs only the one-layer mesh; `FLAPFSI_BENCH_TIP=DIR` writes each mesh's
//! W_tip(t) (one line per step: t, W_tip) to `DIR/tip_<nx>_<ny>_<nz>.csv`, for before/after accuracy checks.

use flapfsi::fem::dynamics::{DynamicsOptions, Integrator, Start};
use flapfsi::fem::material::StVenantKirchhoff;
use flapfsi::fem::mesh::Mesh;
use flapfsi::kinematics::Kinematics;
use std::time::Instant;

fn main() {
    let mat = StVenantKirchhoff::new(9.085e9, 0.3, 1200.0).unwrap();
    let kin = Kinematics::sine(10.0, 0.96);
    let motion = move |t: f64| kin.at(t);
    println!("threads: {}", rayon::current_num_threads());
    let meshes: &[[usize; 3]] = if std::env::var("FLAPFSI_BENCH_MESHES").as_deref() == Ok("1") { &[[40, 16, 1]] } else { &[[40, 16, 1], [40, 16, 4]] };
    for &div in meshes {
        let mesh = Mesh::wing(0.05, 0.02, 1.7e-4, div).unwrap();
        let root = mesh.node_set("root").unwrap().to_vec();
        let tip = mesh.node_set("tip_mid").unwrap().to_vec();
        let t0 = Instant::now();
        let mut opts = DynamicsOptions::default();
        let env = |k: &str| std::env::var(k).ok().map(|v| v.parse::<f64>().unwrap());
        if let Some(v) = env("XB_ACROSS") { opts.reuse_across_steps = v > 0.0; }
        if let Some(v) = env("XB_BELOW") { opts.reuse_below = v; }
        if let Some(v) = env("XB_RATE") { opts.reuse_rate = v; }
        if let Some(v) = env("XB_TOL") { opts.tolerance = v; }
        if let Some(v) = env("XB_DTOL") { opts.displacement_tolerance = v; }
        if let Some(v) = env("XB_DRES") { opts.displacement_residual = v; }
        if let Some(v) = env("XB_ORDER") { opts.predictor_order = v as usize; }
        let mut it = Integrator::new(&mesh, &mat, &root, 0.0, &motion, 0.0, Start::RigidMotion, opts).unwrap();
        let setup = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let mut peak = 0.0f64;
        let mut hist = String::new();
        for k in 1..=100 {
            it.step(1e-3, k).unwrap();
            let w = it.tip_deflection(&tip);
            peak = peak.max(w.abs());
            hist.push_str(&format!("{:.6e},{:.17e}\n", it.state.t, w));
        }
        let beat = t1.elapsed().as_secs_f64();
        if let Ok(dir) = std::env::var("FLAPFSI_BENCH_TIP") {
            std::fs::write(format!("{dir}/tip_{}_{}_{}.csv", div[0], div[1], div[2]), &hist).unwrap();
        }
        let s = it.stats;
        let n = s.steps as f64;
        println!(
            "{div:?}: {} free DOFs; set-up {setup:.2} s; {beat:.2} s per wingbeat; {:.2} Newton iterations, {:.2} factorizations, \
             {:.2} element evaluations per step ({:.2} of them without tangents); {} cut-backs; evaluate {:.2} s, factorize {:.2} s, solve {:.2} s; peak |W_tip| {:.3} mm",
            it.n_free(),
            s.iterations as f64 / n,
            s.factorizations as f64 / n,
            s.evaluations as f64 / n,
            s.force_evaluations as f64 / n,
            s.cutbacks,
            s.time_evaluate_s,
            s.time_factor_s,
            s.time_solve_s,
            1e3 * peak
        );
    }
}
