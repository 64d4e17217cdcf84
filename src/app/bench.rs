//! `flapfsi bench`: wall-time benchmarks of the ROM (also behind `cargo bench --bench rom`).
//!
//! Figures are medians over repeated runs on this machine; nothing here asserts a time.

use super::paper::PAPER_CASES;
use super::sweep::{run_grid, Axis};
use crate::case::{Case, Override};
use crate::rom::integrate::{simulate, Record};
use crate::rom::model::DbetModel;
use anyhow::Result;
use std::path::Path;
use std::time::Instant;

/// One benchmark figure.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Figure {
    pub name: String,
    pub value: f64,
    pub unit: String,
    pub note: String,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn paper_10hz(extra: &[&str]) -> Result<Case> {
    let ov: Vec<Override> = extra.iter().map(|s| Override::parse(s)).collect::<Result<_, _>>()?;
    Ok(Case::from_str_with(PAPER_CASES[2].1, "paper_10hz", Path::new("."), &ov)?)
}

/// ROM wall time per simulated wingbeat: integration of fixed beats, tip recording only.
pub fn rom_per_beat(extra: &[&str], beats: usize) -> Result<Figure> {
    let case = paper_10hz(extra)?;
    let model = DbetModel::from_case(&case)?;
    let mut opt = crate::rom::run_options(&case, Record::Tip);
    opt.beats = beats;
    opt.auto_extend = false;
    let mut times = Vec::new();
    let mut sub = 1;
    for _ in 0..31 {
        let t0 = Instant::now();
        let tr = simulate(&model, &opt)?;
        times.push(t0.elapsed().as_secs_f64() / beats as f64);
        sub = tr.substeps;
        std::hint::black_box(tr.tip.w_tip.last().copied());
    }
    Ok(Figure {
        name: format!("rom_per_wingbeat [{}]", if extra.is_empty() { "1 mode, local drag, 1 ms".into() } else { extra.join(" ") }),
        value: 1e6 * median(times),
        unit: "us".into(),
        note: format!("paper 10 Hz case, {beats} beats, {sub} RK4 sub-step(s) per output step, median of 31"),
    })
}

/// ROM model set-up time (modes, integrals, drag tables).
pub fn rom_setup() -> Result<Figure> {
    let case = paper_10hz(&[])?;
    let times: Vec<f64> = (0..31)
        .map(|_| {
            let t0 = Instant::now();
            let m = DbetModel::from_case(&case);
            std::hint::black_box(m.is_ok());
            t0.elapsed().as_secs_f64()
        })
        .collect();
    Ok(Figure { name: "rom_setup".into(), value: 1e6 * median(times), unit: "us".into(), note: "modes, modal integrals and drag tables, 1 mode".into() })
}

/// A 1,000-case sweep (frequency x amplitude, full case validation per point), all threads.
pub fn sweep_1000() -> Result<Figure> {
    let axes = vec![Axis::parse("kinematics.frequency=8:12.95:0.05")?, Axis::parse("kinematics.amplitude=0.9:1.01:0.0122222")?];
    let n: usize = axes.iter().map(|a| a.values.len()).product();
    let mut times = Vec::new();
    for _ in 0..5 {
        let t0 = Instant::now();
        let r = run_grid(PAPER_CASES[2].1, "paper_10hz", Path::new("."), &[], &axes);
        times.push(t0.elapsed().as_secs_f64());
        anyhow::ensure!(r.iter().all(|p| p.outputs.is_ok()), "a sweep point failed");
    }
    Ok(Figure {
        name: format!("sweep_{n}_cases"),
        value: median(times),
        unit: "s".into(),
        note: format!("{} threads, each case parsed, validated and run to periodic steady state (auto-extend), median of 5", rayon::current_num_threads()),
    })
}

/// All ROM benchmarks.
pub fn all() -> Result<Vec<Figure>> {
    Ok(vec![
        rom_setup()?,
        rom_per_beat(&[], 10)?,
        rom_per_beat(&["rom.drag=exact"], 10)?,
        rom_per_beat(&["rom.drag=global"], 10)?,
        rom_per_beat(&["rom.modes=3", "rom.time_step=5e-4"], 10)?,
        sweep_1000()?,
    ])
}
