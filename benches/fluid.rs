//! `cargo bench --bench fluid`: wall time of the fluid model (figures printed, not asserted).
//!
//! 1. Wake velocity sums, Barnes–Hut tree (θ = 0.5) vs direct, against the number of wake segments
//!    (a rolled sheet of rings), with the tree's worst relative error.
//! 2. UVLM time per step on the paper's flapping case against bound panels and wake size.
//! 3. With `FLUID_BENCH_FULL=1`: the paper's rigid-wing run, 16 x 8, 10 Hz, 5 beats, 1 ms.

use flapfsi::fluid::biot_savart::{direct_sum, Segment};
use flapfsi::fluid::lattice::Lattice;
use flapfsi::fluid::tree::SegmentTree;
use flapfsi::fluid::uvlm::{Pose, StepInput, Uvlm};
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

fn main() {
    println!("# wake sums: all wake points (one per segment) as targets");
    println!("{:>9} {:>12} {:>12} {:>10} {:>12}", "segments", "tree ms", "direct ms", "speed-up", "tree max err");
    for rows in [25usize, 50, 100, 200, 400] {
        let segs = sheet(rows, 40);
        let targets: Vec<Vector3<f64>> = segs.iter().map(|s| s.a).collect();
        let t0 = Instant::now();
        let tree = SegmentTree::build(&segs, 0.5, 5e-4);
        let ut: Vec<Vector3<f64>> = targets.par_iter().map(|x| tree.velocity(x)).collect();
        let t_tree = t0.elapsed().as_secs_f64() * 1e3;
        let (t_direct, err) = if segs.len() <= 16000 {
            let t0 = Instant::now();
            let ud: Vec<Vector3<f64>> = targets.par_iter().map(|x| direct_sum(x, &segs, 5e-4)).collect();
            let td = t0.elapsed().as_secs_f64() * 1e3;
            let umax = ud.iter().map(|u| u.norm()).fold(0.0, f64::max);
            let e = ud.iter().zip(&ut).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max) / umax;
            (td, e)
        } else {
            (f64::NAN, f64::NAN)
        };
        println!("{:>9} {:>12.2} {:>12.2} {:>10.1} {:>12.2e}", segs.len(), t_tree, t_direct, t_direct / t_tree, err);
    }

    println!("# UVLM on the paper's case (10 Hz, 0.96 rad, 1 ms, all free edges shedding)");
    let full = std::env::var("FLUID_BENCH_FULL").is_ok();
    let cases: Vec<(usize, usize, usize)> = if full { vec![(16, 8, 500)] } else { vec![(8, 4, 100), (16, 8, 100)] };
    for (ns, nc, steps) in cases {
        let lat = Lattice::rectangular(0.05, 0.02, ns, nc, 0.25).unwrap().with_span_inset(0.0, 0.25).unwrap();
        let mut cfg = flapfsi::fluid::uvlm::UvlmConfig::all_free_edges(1.25, 1e-3);
        cfg.core_radius = 0.5 * 0.02 / nc as f64;
        cfg.bound_core_for_wake = 0.02 / nc as f64;
        cfg.core_growth = flapfsi::fluid::uvlm::squire_growth(1.5e-5, 1.0);
        let mut u = Uvlm::new(lat, cfg).unwrap();
        let t_all = Instant::now();
        let mut t_block = Instant::now();
        for k in 1..=steps {
            let t = k as f64 * 1e-3;
            let w = 2.0 * std::f64::consts::PI * 10.0;
            let (a, ad) = (0.96 * (w * t).sin(), 0.96 * w * (w * t).cos());
            let pose = Pose::flap(a, Vector3::zeros());
            let om = Vector3::new(ad, 0.0, 0.0);
            let gv: Vec<Vector3<f64>> = u.lattice.grid.iter().map(|p| om.cross(&pose.apply(p))).collect();
            if u.step(&StepInput { t, pose, grid_velocity: &gv, moment_point: Vector3::zeros() }).is_err() {
                println!("  diverged at step {k}");
                break;
            }
            if k % 50 == 0 {
                let (np, nr) = u.wake_size();
                println!(
                    "  {ns:>2} x {nc}: steps {:>4}-{k:<4} {:>8.2} ms/step, wake {np} points / {nr} rings / {} segments",
                    k - 49,
                    t_block.elapsed().as_secs_f64() * 1e3 / 50.0,
                    u.wake_segments().len()
                );
                t_block = Instant::now();
            }
        }
        println!("  {ns} x {nc}: {steps} steps in {:.2} s", t_all.elapsed().as_secs_f64());
    }
}
