//! Tip-deflection history and its analysis, shared by every model.
//!
//! W_tip(t) is the body-frame out-of-plane deflection of the tip's mid-chord mid-surface point
//! (CONTRACT.md). The last beat is fitted with a fifth-order Fourier series (as the paper does);
//! from the fit come the peak (mean of the largest excursion towards +z and towards -z, i.e. the
//! upstroke and downstroke maxima the paper averages), the harmonic magnitudes, and the lag of each
//! extreme behind the stroke reversal it follows. Whether the run has reached periodic steady state
//! is judged by the change of W_tip from the previous beat to the last.

use super::fourier::{FitError, FourierFit};
use crate::kinematics::Kinematics;
use serde::Serialize;

/// The sampled tip history of a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct TipHistory {
    pub t: Vec<f64>,
    pub alpha: Vec<f64>,
    pub w_tip: Vec<f64>,
}

impl TipHistory {
    pub fn push(&mut self, t: f64, alpha: f64, w: f64) {
        self.t.push(t);
        self.alpha.push(alpha);
        self.w_tip.push(w);
    }

    /// Index range of the samples in beat `b` (0-based): t in [b T, (b + 1) T).
    pub fn beat_range(&self, period: f64, b: usize) -> std::ops::Range<usize> {
        let eps = 1e-9 * period;
        let lo = b as f64 * period - eps;
        let hi = (b + 1) as f64 * period - eps;
        let start = self.t.partition_point(|&t| t < lo);
        let end = self.t.partition_point(|&t| t < hi);
        start..end
    }
}

/// The analysis of the last beat.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TipAnalysis {
    /// Mean of the two excursion maxima, m.
    pub peak_m: f64,
    /// Largest W_tip towards +z, m (the excursion after the top reversal, end of the upstroke).
    pub peak_up_m: f64,
    /// Largest W_tip towards -z, m, as a positive number (after the bottom reversal).
    pub peak_down_m: f64,
    /// Magnitudes of harmonics 1..5, m.
    pub harmonics_m: Vec<f64>,
    /// Mean value of W_tip over the beat, m.
    pub mean_m: f64,
    /// Delay of the +z extreme after the top reversal and of the -z extreme after the bottom
    /// reversal, s, and their mean as a fraction of the period.
    pub lag_up_s: f64,
    pub lag_down_s: f64,
    pub lag_phase: f64,
    /// Largest |W_tip(t) - W_tip(t - T)| over the last beat relative to the peak (NaN for one beat).
    pub steady_change: f64,
    /// Whether that change is within the case's tolerance.
    pub steady: bool,
    /// Index of the analysed beat (0-based) and the number simulated.
    pub beat: usize,
    /// `peak_m` of every beat, m (the same fit, beat by beat).
    pub beat_peaks_m: Vec<f64>,
    /// Mean of `beat_peaks_m` and of the harmonic magnitudes over the settled beats — the third to the
    /// last (the last alone for fewer than three) — and half the range of those peaks relative to their
    /// mean: the estimate to report for a response that repeats only to within that scatter (the coupled
    /// free-wake UVLM).
    pub settled_peak_m: f64,
    pub settled_harmonics_m: Vec<f64>,
    pub settled_scatter: f64,
}

/// Fits `order` harmonics to beat `b` of a history.
pub fn fit_beat(h: &TipHistory, period: f64, b: usize, order: usize) -> Result<FourierFit, FitError> {
    let r = h.beat_range(period, b);
    let mut fit = FourierFit::fit(&h.t[r.clone()], &h.w_tip[r], period, order)?;
    // Express the fit relative to the start of the beat so phases read the same in every beat.
    let t0 = b as f64 * period;
    if (fit.t0 - t0).abs() > 0.0 {
        let shift = std::f64::consts::TAU / period * (t0 - fit.t0);
        for (n, (a, bb)) in fit.a.iter_mut().zip(fit.b.iter_mut()).enumerate() {
            let (s, c) = ((n + 1) as f64 * shift).sin_cos();
            let (a1, b1) = (*a * c + *bb * s, -*a * s + *bb * c);
            *a = a1;
            *bb = b1;
        }
        fit.t0 = t0;
    }
    Ok(fit)
}

/// Auto-extension with `stall` stops when a beat's change is at least this fraction of the previous beat's.
pub const STALL_RATIO: f64 = 0.9;

/// Whether a run that has completed `beats_done` beats (its target) should run one more: while the
/// beat-to-beat change of W_tip ([`beat_change`] of the last beat) is undefined or above `tolerance`.
/// With `stall` (coupled runs), also stop once the change has stalled above the tolerance — it fell by
/// less than 1 − [`STALL_RATIO`] in a beat: the jitter of a free wake that meets the wing every stroke,
/// which more beats do not remove (the settled estimate is then reported). Decided at the top of the beat
/// loop, so that a restart from the last target beat decides as the uninterrupted run did after it.
pub fn extend_another_beat(h: &TipHistory, period: f64, beats_done: usize, tolerance: f64, stall: bool) -> bool {
    let change = beat_change(h, period, beats_done - 1);
    let stalled = stall && beats_done >= 3 && change >= STALL_RATIO * beat_change(h, period, beats_done - 2);
    change.is_nan() || (change > tolerance && !stalled)
}

/// Relative change of W_tip from beat b-1 to beat b. When the step divides the period the samples
/// are compared directly; otherwise both beats' fifth-order fits are compared on a fine phase grid.
pub fn beat_change(h: &TipHistory, period: f64, b: usize) -> f64 {
    if b == 0 {
        return f64::NAN;
    }
    let cur = h.beat_range(period, b);
    let prev = h.beat_range(period, b - 1);
    let scale = h.w_tip[cur.clone()].iter().fold(0.0f64, |m, w| m.max(w.abs()));
    if scale == 0.0 {
        let prev_scale = h.w_tip[prev].iter().fold(0.0f64, |m, w| m.max(w.abs()));
        return if prev_scale == 0.0 { 0.0 } else { f64::INFINITY };
    }
    let aligned = cur.len() == prev.len()
        && cur
            .clone()
            .zip(prev.clone())
            .all(|(i, j)| ((h.t[i] - h.t[j]) - period).abs() < 1e-9 * period);
    if aligned {
        cur.zip(prev)
            .map(|(i, j)| (h.w_tip[i] - h.w_tip[j]).abs())
            .fold(0.0, f64::max)
            / scale
    } else {
        match (fit_beat(h, period, b, 5), fit_beat(h, period, b - 1, 5)) {
            (Ok(fc), Ok(fp)) => (0..400)
                .map(|i| {
                    let t = (b as f64 + i as f64 / 400.0) * period;
                    (fc.eval(t) - fp.eval(t - period)).abs()
                })
                .fold(0.0, f64::max)
                / scale,
            _ => f64::NAN,
        }
    }
}

/// Analyses the last complete beat of a history with `beats` beats.
pub fn analyse(
    h: &TipHistory,
    kin: &Kinematics,
    beats: usize,
    steady_tolerance: f64,
) -> Result<TipAnalysis, FitError> {
    let period = kin.period();
    let b = beats - 1;
    let fit = fit_beat(h, period, b, 5)?;
    let ((t_max, w_max), (t_min, w_min)) = fit.extrema();
    let (t_top, t_bottom) = kin.reversal_times();
    let wrap = |d: f64| (d + 0.5 * period).rem_euclid(period) - 0.5 * period;
    let lag_up = wrap(t_max - t_top);
    let lag_down = wrap(t_min - t_bottom);
    let change = beat_change(h, period, b);
    let mut beat_peaks = Vec::with_capacity(beats);
    let mut settled_h = vec![0.0; fit.harmonics().len()];
    let first_settled = if beats >= 3 { 2 } else { b };
    for k in 0..beats {
        let f = if k == b { fit.clone() } else { fit_beat(h, period, k, 5)? };
        let ((_, up), (_, down)) = f.extrema();
        beat_peaks.push(0.5 * (up.max(0.0) + (-down).max(0.0)));
        if k >= first_settled {
            for (acc, v) in settled_h.iter_mut().zip(f.harmonics()) {
                *acc += v;
            }
        }
    }
    let settled = &beat_peaks[first_settled..];
    let n_settled = settled.len() as f64;
    let settled_peak = settled.iter().sum::<f64>() / n_settled;
    let spread = settled.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - settled.iter().cloned().fold(f64::INFINITY, f64::min);
    Ok(TipAnalysis {
        peak_m: 0.5 * (w_max.max(0.0) + (-w_min).max(0.0)),
        peak_up_m: w_max,
        peak_down_m: -w_min,
        harmonics_m: fit.harmonics(),
        mean_m: fit.a0,
        lag_up_s: lag_up,
        lag_down_s: lag_down,
        lag_phase: 0.5 * (lag_up + lag_down) / period,
        steady_change: change,
        steady: change.is_finite() && change <= steady_tolerance,
        beat: b,
        beat_peaks_m: beat_peaks.clone(),
        settled_peak_m: settled_peak,
        settled_harmonics_m: settled_h.iter().map(|v| v / n_settled).collect(),
        settled_scatter: if settled_peak > 0.0 { 0.5 * spread / settled_peak } else { 0.0 },
    })
}

/// Stroke phase in [0, 1) of time t: zero at the bottom reversal (start of the upstroke).
pub fn stroke_phase(kin: &Kinematics, t: f64) -> f64 {
    let (_, t_bottom) = kin.reversal_times();
    ((t - t_bottom) / kin.period()).rem_euclid(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// For W = A sin(2 pi f t - d) + c sin(6 pi f t) under alpha = sin(2 pi f t), the analysis must
    /// return the first and third harmonic magnitudes exactly and, for c = 0, a lag of d/(2 pi f)
    /// after the reversals (which are at T/4 and 3T/4) plus the quarter period of the sine.
    #[test]
    fn analysis_of_a_synthetic_response() {
        let f = 10.0;
        let kin = Kinematics::sine(f, 1.0);
        let (amp, d, c) = (0.01, 0.4, 0.002);
        let mut h = TipHistory::default();
        let dt = 1e-3;
        for n in 0..=300 {
            let t = n as f64 * dt;
            let w = amp * (TAU * f * t - d).sin() + c * (3.0 * TAU * f * t).sin();
            h.push(t, kin.at(t).alpha, w);
        }
        let a = analyse(&h, &kin, 3, 1e-3).unwrap();
        assert!((a.harmonics_m[0] - amp).abs() < 1e-13);
        assert!((a.harmonics_m[2] - c).abs() < 1e-13);
        assert!(a.harmonics_m[1] < 1e-13 && a.harmonics_m[3] < 1e-13);
        assert!(a.steady && a.steady_change < 1e-12);
        // without the third harmonic: peak = amp, lag = d / (2 pi f)
        let mut h1 = TipHistory::default();
        for n in 0..=300 {
            let t = n as f64 * dt;
            h1.push(t, kin.at(t).alpha, amp * (TAU * f * t - d).sin());
        }
        let a1 = analyse(&h1, &kin, 3, 1e-3).unwrap();
        assert!((a1.peak_m - amp).abs() < 1e-12);
        let lag = d / (TAU * f);
        assert!((a1.lag_up_s - lag).abs() < 1e-9 && (a1.lag_down_s - lag).abs() < 1e-9, "{} {}", a1.lag_up_s, lag);
    }

    use std::f64::consts::TAU;

    #[test]
    fn a_growing_response_is_not_steady() {
        let kin = Kinematics::sine(10.0, 1.0);
        let mut h = TipHistory::default();
        for n in 0..=300 {
            let t = n as f64 * 1e-3;
            h.push(t, 0.0, (1.0 + t) * (TAU * 10.0 * t).sin());
        }
        let a = analyse(&h, &kin, 3, 1e-3).unwrap();
        assert!(!a.steady && a.steady_change > 0.01);
    }

    /// Per-beat peaks and the settled estimate: for W = (1 + ε_b) A sin(2π f t) with a beat-dependent
    /// amplitude factor ε_b = 0, 0.5, 0.02, −0.02, 0.01 (a start-up beat, then jitter) the per-beat peaks are
    /// (1 + ε_b) A, the settled peak the mean over beats 3–5, A (1 + 0.01/3), its scatter half the range,
    /// 0.02, and the settled first harmonic the mean amplitude (to the 1e-12 of the fit).
    #[test]
    fn settled_peak_is_the_mean_over_beats_three_on() {
        let (f, amp) = (10.0, 0.01);
        let kin = Kinematics::sine(f, 1.0);
        let eps = [0.0, 0.5, 0.02, -0.02, 0.01];
        let mut h = TipHistory::default();
        for n in 0..=500 {
            let t = n as f64 * 1e-3;
            let b = ((n.max(1) - 1) / 100).min(4);
            h.push(t, kin.at(t).alpha, (1.0 + eps[b]) * amp * (TAU * f * t).sin());
        }
        let a = analyse(&h, &kin, 5, 1e-3).unwrap();
        for (p, e) in a.beat_peaks_m.iter().zip(eps) {
            assert!((p - (1.0 + e) * amp).abs() < 1e-12, "{p} vs {}", (1.0 + e) * amp);
        }
        assert!((a.settled_peak_m - amp * (1.0 + 0.01 / 3.0)).abs() < 1e-12, "{}", a.settled_peak_m);
        assert!((a.settled_scatter - 0.02 / (1.0 + 0.01 / 3.0)).abs() < 1e-9, "{}", a.settled_scatter);
        assert!((a.settled_harmonics_m[0] - amp * (1.0 + 0.01 / 3.0)).abs() < 1e-12);
    }
}
