//! `flapfsi rom CASE`: the reduced-order model of one case, with its output files.

use crate::case::Case;
use crate::post::output::OutputDir;
use crate::post::plots::{Chart, Series, Style};
use crate::kinematics::Kinematics;
use crate::post::tip::{stroke_phase, TipHistory};
use crate::rom::integrate::Record;
use crate::rom::model::FORCE_NAMES;
use crate::rom::{self, RomRun};
use anyhow::{Context, Result};
use serde_json::{json, Value};

/// The summary every model shares (CONTRACT.md), for a ROM run.
pub fn summary(case: &Case, r: &RomRun) -> Value {
    let t = &r.tip;
    let mut s = json!({
        "case": case.name,
        "model": "rom",
        "flap_frequency_hz": case.kinematics.frequency,
        "amplitude_rad": r.model.kinematics.peak_amplitude(),
        "natural_frequencies_hz": r.model.natural_frequencies_hz(),
        "tip": t,
        "beats": r.trajectory.beats,
        "wall_time_s": r.wall_time_s,
        "wall_time_per_beat_s": r.wall_time_s / r.trajectory.beats as f64,
        "rom": {
            "modes": r.model.n,
            "mode_source": case.rom.mode_source,
            "drag": case.rom.drag,
            "added_mass": case.rom.added_mass,
            "centrifugal_stiffening": case.rom.centrifugal_stiffening,
            "youngs_modulus_pa": case.rom_youngs_modulus(),
            "root_offset_m": case.wing.root_offset,
            "time_step_s": case.rom.time_step,
            "substeps": r.trajectory.substeps,
            "in_air_frequencies_hz": r.model.in_air_frequencies_hz(),
        },
    });
    if let crate::rom::model::ModeShapes::Fe(fe) = &r.model.shapes {
        s["rom"]["fe_mode_classes"] = json!(fe.classes);
    }
    s["warnings"] = json!(warnings(case, r));
    if !r.force_peaks_tip_n.is_empty() {
        s["forces"] = json!(r.force_peaks_tip_n);
        s["forces_unit"] = json!("N: peak over the last beat of each mode-1 modal force divided by phi_1(L), i.e. the tip load doing the same modal work");
        s["forces_by_mode"] = json!(r.force_peaks_modal);
        s["fluid"] = json!({
            "peak_normal_force_n": r.peak_normal_force_n,
            "peak_root_moment_nm": r.peak_root_moment_nm,
        });
        s["physics"] = json!(r.physics);
    }
    s
}

/// Warnings about a run: not periodic yet, or outside the small-deflection model's validity.
pub fn warnings(case: &Case, r: &RomRun) -> Vec<String> {
    let mut w = Vec::new();
    if !r.tip.steady {
        w.push(format!(
            "case {}: W_tip changed by {:.2e} of its peak between the last two of {} beats \
             (tolerance {:.1e}); the response is not yet periodic — raise run.beats or run.max_beats",
            case.name, r.tip.steady_change, r.trajectory.beats, case.run.steady_tolerance
        ));
    }
    let beta = r.tip.peak_m / case.wing.length;
    if beta > 0.5 {
        w.push(format!(
            "case {}: the peak tip deflection is {:.0}% of the wing length; the ROM assumes small \
             deflection (the paper's experiment reaches 37%), so treat this result as qualitative",
            case.name,
            100.0 * beta
        ));
    }
    w
}

/// Runs the ROM on a case and writes summary.json, tip.csv, forces.csv, force_terms.csv and plots.
pub fn run(case: &Case, out: &OutputDir) -> Result<RomRun> {
    let r = rom::run(case, Record::Full).with_context(|| format!("case {}: ROM run failed", case.name))?;
    write(case, &r, out)?;
    Ok(r)
}

/// Writes a ROM run's files.
pub fn write(case: &Case, r: &RomRun, out: &OutputDir) -> Result<()> {
    let tr = &r.trajectory;
    let tip = &tr.tip;
    out.write_csv(
        "tip.csv",
        &["t", "alpha", "w_tip"],
        (0..tip.t.len()).map(|i| vec![tip.t[i], tip.alpha[i], tip.w_tip[i]]),
    )?;
    out.write_csv(
        "forces.csv",
        &["t", "alpha", "normal_force", "root_moment"],
        (0..tip.t.len()).map(|i| vec![tip.t[i], tip.alpha[i], tr.normal_force[i], tr.root_moment[i]]),
    )?;
    let tip1 = r.model.integrals.tip[0].abs();
    let mut header = vec!["t", "alpha", "stroke_phase"];
    header.extend(FORCE_NAMES.iter());
    out.write_csv(
        "force_terms.csv",
        &header,
        (0..tip.t.len()).map(|i| {
            let mut row = vec![tip.t[i], tip.alpha[i], stroke_phase(&r.model.kinematics, tip.t[i])];
            row.extend(tr.terms[i][0].values.iter().map(|v| v / tip1));
            row
        }),
    )?;
    out.write_json("summary.json", &summary(case, r))?;
    tip_chart(case, std::slice::from_ref(r), &[case.name.as_str()]).save(&out.path, "tip_vs_phase")?;
    force_chart(case, r).save(&out.path, "force_terms")?;
    Ok(())
}

/// Samples of the last two beats as (stroke phase in cycles from a bottom reversal, value).
pub fn last_two_beats(r: &RomRun, values: &[f64]) -> Vec<(f64, f64)> {
    last_two_beats_of(&r.trajectory.tip, &r.model.kinematics, values)
}

/// As [`last_two_beats`] for any model's tip history (`values` sampled at `tip.t`).
pub fn last_two_beats_of(tip: &TipHistory, kin: &Kinematics, values: &[f64]) -> Vec<(f64, f64)> {
    let period = kin.period();
    let (_, t_bottom) = kin.reversal_times();
    // The last two whole cycles that start at a bottom reversal.
    let x_last = tip.t.last().map(|t| (t - t_bottom) / period).unwrap_or(0.0);
    let first = (x_last + 1e-9).floor() - 2.0;
    tip.t
        .iter()
        .zip(values)
        .filter_map(|(t, v)| {
            let x = (t - t_bottom) / period - first;
            (0.0..=2.0 + 1e-9).contains(&x).then_some((x, *v))
        })
        .collect()
}

/// Downstroke intervals (from a top to the next bottom reversal) over two cycles.
pub fn downstroke_bands(r: &RomRun) -> Vec<(f64, f64)> {
    downstroke_bands_of(&r.model.kinematics)
}

/// As [`downstroke_bands`] for a kinematics.
pub fn downstroke_bands_of(kin: &Kinematics) -> Vec<(f64, f64)> {
    let (t_top, t_bottom) = kin.reversal_times();
    let p = ((t_top - t_bottom) / kin.period()).rem_euclid(1.0);
    vec![(p, 1.0), (1.0 + p, 2.0)]
}

/// W_tip vs stroke phase over two cycles, downstrokes shaded (the paper's Fig. 5).
pub fn tip_chart(case: &Case, runs: &[RomRun], names: &[&str]) -> Chart {
    Chart {
        title: format!("Tip deflection, {} (ROM)", case.name),
        x_label: "stroke phase (cycles from the bottom reversal; grey: downstroke)".into(),
        y_label: "W_tip (cm)".into(),
        y_scale: 100.0,
        bands: runs.first().map(downstroke_bands).unwrap_or_default(),
        series: runs
            .iter()
            .zip(names)
            .map(|(r, n)| Series::new(n, last_two_beats(r, &r.trajectory.tip.w_tip), Style::Line))
            .collect(),
    }
}

/// The modal force terms vs stroke phase (the paper's Fig. 7), as tip-equivalent loads.
pub fn force_chart(case: &Case, r: &RomRun) -> Chart {
    let tip1 = r.model.integrals.tip[0].abs();
    let mut series = Vec::new();
    for (i, name) in FORCE_NAMES.iter().enumerate().take(7) {
        let v: Vec<f64> = r.trajectory.terms.iter().map(|t| t[0].values[i] / tip1).collect();
        let style = if i >= 5 { Style::Dashed } else { Style::Line };
        series.push(Series::new(name, last_two_beats(r, &v), style));
    }
    Chart {
        title: format!("Mode-1 force terms, {} (ROM)", case.name),
        x_label: "stroke phase (cycles from the bottom reversal; grey: downstroke)".into(),
        y_label: "tip-equivalent force (mN)".into(),
        y_scale: 1000.0,
        bands: downstroke_bands(r),
        series,
    }
}

/// A one-paragraph human summary of a ROM run.
pub fn describe(case: &Case, r: &RomRun) -> String {
    let h = &r.tip.harmonics_m;
    format!(
        "{}: ROM ({} mode(s), drag {:?}) at {} Hz: peak W_tip {:.3} cm (up {:.3}, down {:.3}), \
         H1 {:.3} cm, H3 {:.3} cm, peak lag {:.3} of a period; f1 {:.2} Hz in vacuo, {:.2} Hz in air; \
         {} beats, {:.1} us",
        case.name,
        r.model.n,
        case.rom.drag,
        case.kinematics.frequency,
        100.0 * r.tip.peak_m,
        100.0 * r.tip.peak_up_m,
        100.0 * r.tip.peak_down_m,
        100.0 * h[0],
        100.0 * h[2],
        r.tip.lag_phase,
        r.model.natural_frequencies_hz()[0],
        r.model.in_air_frequencies_hz()[0],
        r.trajectory.beats,
        1e6 * r.wall_time_s
    )
}
