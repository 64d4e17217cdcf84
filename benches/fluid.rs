//! `cargo bench --bench fluid`: wall time of the fluid model (figures printed, not asserted).
//!
//! 1. Wake velocity sums, Barnes–Hut tree (θ = 0.5) vs direct, against the number of wake segments
//!    (a rolled sheet of rings, every segment's start point a target), with the tree's worst relative
//!    error and log-log fits of the cost exponent.
//! 2. UVLM time per step on the paper's flapping case (10 Hz, 0.96 rad, 1 ms, all free edges) against
//!    the bound panels, for the all-ring wake (direct sums, the reference) and the far-wake particle model
//!    (50 ring rows, particles amalgamated in quarter-chord cells, two-period lifetime), with the wake size.
//! 3. With `FLUID_BENCH_FULL=1`: the paper's rigid-wing run, 16 x 8, 5 beats, particle far wake, per beat.
//!
//! Each figure is the best of `FLUID_BENCH_REPEAT` (default 3) repeats: the machine is shared.

use flapfsi::fluid::biot_savart::{direct_sum, Segment};
use flapfsi::fluid::lattice::Lattice;
use flapfsi::fluid::tree::SegmentTree;
use flapfsi::fluid::uvlm::{squire_growth, Pose, StepInput, Uvlm, UvlmConfig, NU_AIR};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::time::Instant;

fn sheet(n_rows: usize, n_cols: usize) -> Vec<Segment> {
    let mut segs = Vec::new();
    let p = |r: usize, c: usize| {
        let th = 0.05 * r as f64;
        let rad = 0.01 + 0.0005 * r as f64;
        Vector3::new(rad * th.cos(), 0.05 * c as f64 / n_cols as f64, rad * th.sin())
    };
    for r in 0..n_rows {
        for c in 0..n_cols {
            segs.push(Segment { a: p(r, c), b: p(r, c + 1), gamma: 1e-3 * ((r * 7 + c * 3) % 11) as f64, core: 5e-4 });
            segs.push(Segment { a: p(r, c), b: p(r + 1, c), gamma: -1e-3 * ((r * 5 + c) % 7) as f64, core: 5e-4 });
        }
    }
    segs
}

fn best_of<T>(n: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..n {
        let t0 = Instant::now();
        let r = f();
        best = best.min(t0.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.expect("n >= 1"))
}

/// Least-squares slope of log y against log x.
fn exponent(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// The UVLM of the paper's case on an ns x nc lattice; `particles` selects the far-wake particle model.
fn paper_uvlm(ns: usize, nc: usize, particles: bool, theta: f64) -> Uvlm {
    let lat = Lattice::rectangular(0.05, 0.02, ns, nc, 0.25).unwrap().with_span_inset(0.0, 0.25).unwrap();
    let mut cfg = UvlmConfig::all_free_edges(1.25, 1e-3);
    let panel = 0.02 / nc as f64;
    cfg.core_radius = 0.5 * panel;
    cfg.bound_core_for_wake = panel;
    cfg.core_growth = squire_growth(NU_AIR, 1.0);
    cfg.theta = theta;
    if particles {
        cfg.ring_rows = Some(50);
        cfg.particle_cell = 0.25 * 0.02;
        cfg.particle_lifetime = Some(0.2);
    }
    Uvlm::new(lat, cfg).unwrap()
}

fn flap_step(u: &mut Uvlm, k: usize) -> bool {
    let t = k as f64 * 1e-3;
    let w = 2.0 * std::f64::consts::PI * 10.0;
    let (a, ad) = (0.96 * (w * t).sin(), 0.96 * w * (w * t).cos());
    let pose = Pose::flap(a, Vector3::zeros());
    let om = Vector3::new(ad, 0.0, 0.0);
    let gv: Vec<Vector3<f64>> = u.lattice.grid.iter().map(|p| om.cross(&pose.apply(p))).collect();
    u.step(&StepInput { t, pose, grid_velocity: &gv, moment_point: Vector3::zeros() }).is_ok()
}

fn main() {
    let rep: usize = std::env::var("FLUID_BENCH_REPEAT").ok().and_then(|v| v.parse().ok()).unwrap_or(3).max(1);
    println!("# 1. wake sums: all wake points (one per segment) as targets, best of {rep}");
    println!("{:>9} {:>12} {:>12} {:>10} {:>12}", "segments", "tree ms", "direct ms", "speed-up", "tree max err");
    let (mut n_t, mut t_t, mut n_d, mut t_d) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for rows in [25usize, 50, 100, 200, 400] {
        let segs = sheet(rows, 40);
        let targets: Vec<Vector3<f64>> = segs.iter().map(|s| s.a).collect();
        let (tt, ut) = best_of(rep, || {
            let tree = SegmentTree::build(&segs, 0.5, 5e-4);
            targets.par_iter().map(|x| tree.velocity(x)).collect::<Vec<_>>()
        });
        n_t.push(segs.len() as f64);
        t_t.push(tt);
        let (td, err) = if segs.len() <= 16000 {
            let (td, ud) = best_of(if segs.len() > 4000 { 1 } else { rep }, || targets.par_iter().map(|x| direct_sum(x, &segs, 5e-4)).collect::<Vec<_>>());
            let umax = ud.iter().map(|u| u.norm()).fold(0.0, f64::max);
            n_d.push(segs.len() as f64);
            t_d.push(td);
            (td, ud.iter().zip(&ut).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max) / umax)
        } else {
            (f64::NAN, f64::NAN)
        };
        println!("{:>9} {:>12.2} {:>12.2} {:>10.1} {:>12.2e}", segs.len(), 1e3 * tt, 1e3 * td, td / tt, err);
    }
    println!("  cost exponent (log-log fit, all sizes): tree {:.2}, direct {:.2}", exponent(&n_t, &t_t), exponent(&n_d, &t_d));

    let full = std::env::var("FLUID_BENCH_FULL").is_ok();
    if !full {
        println!("# 2. UVLM step on the paper's case (10 Hz, 0.96 rad, 1 ms, all free edges), steps 51-100 and 151-200");
        for (ns, nc) in [(4usize, 2usize), (8, 4), (16, 8)] {
            for (particles, label) in [(false, "all rings, direct"), (true, "particle far wake, direct")] {
                if !particles && ns > 8 {
                    continue; // hours on this machine: the all-ring wake grows as N^2
                }
                let mut u = paper_uvlm(ns, nc, particles, 0.0);
                let mut t_block = Instant::now();
                for k in 1..=200 {
                    if !flap_step(&mut u, k) {
                        println!("  {ns:>2} x {nc} {label}: diverged at step {k}");
                        break;
                    }
                    if k == 50 || k == 150 {
                        t_block = Instant::now();
                    }
                    if k == 100 || k == 200 {
                        let (np, nr) = u.wake_size();
                        println!(
                            "  {ns:>2} x {nc} {label:<26} steps {:>3}-{k:<3} {:>8.2} ms/step, wake {np} points ({} particles), {nr} rings, {} segments",
                            k - 49,
                            t_block.elapsed().as_secs_f64() * 1e3 / 50.0,
                            u.particles.len(),
                            u.wake_segments().len()
                        );
                    }
                }
            }
        }
    } else {
        println!("# 3. the paper's rigid-wing run: 16 x 8, 10 Hz, 5 beats, 1 ms, particle far wake");
        let mut u = paper_uvlm(16, 8, true, 0.0);
        let t_all = Instant::now();
        let mut t_block = Instant::now();
        for k in 1..=500 {
            if !flap_step(&mut u, k) {
                println!("  diverged at step {k}");
                break;
            }
            if k % 100 == 0 {
                let (np, nr) = u.wake_size();
                println!("  beat {}: {:>8.2} ms/step, wake {np} points ({} particles), {nr} rings", k / 100, t_block.elapsed().as_secs_f64() * 10.0, u.particles.len());
                t_block = Instant::now();
            }
        }
        println!("  500 steps in {:.1} s", t_all.elapsed().as_secs_f64());
    }
}
