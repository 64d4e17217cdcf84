//! Least-squares Fourier series fit over one period, as the paper fits W_tip (Sec. 4: "a
//! fifth-order Fourier series ... the final wingbeat simulated").

use std::f64::consts::TAU;

/// w(t) ~ a0 + sum_{n=1..N} [a_n cos(n w (t - t0)) + b_n sin(n w (t - t0))].
#[derive(Debug, Clone, PartialEq)]
pub struct FourierFit {
    pub period: f64,
    pub t0: f64,
    pub a0: f64,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

/// Why a fit could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FitError {
    #[error("a Fourier fit of order {order} needs at least {need} samples in the period, found {found}")]
    TooFewSamples { order: usize, need: usize, found: usize },
    #[error("the samples contain a non-finite value")]
    NonFinite,
    #[error("the sample times do not determine the Fourier coefficients (all samples at a few phases)")]
    Degenerate,
}

/// [1, cos x, sin x, cos 2x, sin 2x, ...] up to `order`, from one sin_cos.
fn basis_row(x: f64, order: usize, row: &mut [f64]) {
    let (s1, c1) = x.sin_cos();
    let (mut s, mut c) = (s1, c1);
    row[0] = 1.0;
    for h in 0..order {
        row[1 + 2 * h] = c;
        row[2 + 2 * h] = s;
        (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
    }
}

impl FourierFit {
    /// Fits order-`order` harmonics of `period` to samples (t_i, w_i) by linear least squares
    /// (SVD, so it stays exact for any sampling that determines the coefficients).
    pub fn fit(t: &[f64], w: &[f64], period: f64, order: usize) -> Result<FourierFit, FitError> {
        let n = t.len().min(w.len());
        let unknowns = 2 * order + 1;
        if n < unknowns {
            return Err(FitError::TooFewSamples {
                order,
                need: unknowns,
                found: n,
            });
        }
        if t.iter().chain(w).any(|v| !v.is_finite()) {
            return Err(FitError::NonFinite);
        }
        let t0 = t[0];
        let om = TAU / period;
        // Normal equations G c = r of the least-squares problem, the basis row of each sample built
        // from one sin_cos by the angle-addition recurrence. For samples spread over a period G is
        // close to diagonal (n/2 I), so its Cholesky factor is well conditioned; an ill-posed
        // sampling is caught as a failed factorisation.
        let mut g = nalgebra::DMatrix::<f64>::zeros(unknowns, unknowns);
        let mut r = nalgebra::DVector::<f64>::zeros(unknowns);
        let mut row = vec![0.0; unknowns];
        for i in 0..n {
            basis_row(om * (t[i] - t0), order, &mut row);
            for j in 0..unknowns {
                r[j] += row[j] * w[i];
                for k in j..unknowns {
                    g[(j, k)] += row[j] * row[k];
                }
            }
        }
        for j in 0..unknowns {
            for k in 0..j {
                g[(j, k)] = g[(k, j)];
            }
        }
        let c = g.cholesky().ok_or(FitError::Degenerate)?.solve(&r);
        Ok(FourierFit {
            period,
            t0,
            a0: c[0],
            a: (0..order).map(|h| c[1 + 2 * h]).collect(),
            b: (0..order).map(|h| c[2 + 2 * h]).collect(),
        })
    }

    pub fn eval(&self, t: f64) -> f64 {
        let (s1, c1) = (TAU / self.period * (t - self.t0)).sin_cos();
        let (mut s, mut c) = (s1, c1);
        let mut v = self.a0;
        for (a, b) in self.a.iter().zip(&self.b) {
            v += a * c + b * s;
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
        }
        v
    }

    /// Magnitudes sqrt(a_n^2 + b_n^2) of harmonics 1..N.
    pub fn harmonics(&self) -> Vec<f64> {
        self.a.iter().zip(&self.b).map(|(a, b)| a.hypot(*b)).collect()
    }

    /// (time, value) of the largest and of the smallest value over one period, from a fine scan
    /// refined by golden-section search.
    pub fn extrema(&self) -> ((f64, f64), (f64, f64)) {
        // Harmonics up to 5 put extrema at least T/10 apart: 600 samples bracket each one.
        crate::numeric::periodic_extrema(|t| self.eval(t), self.t0, self.period, 600)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic signal made of harmonics 0..5 is reproduced exactly (to round-off) by the fit,
    /// for uniform and for jittered sampling, and its extrema match a dense scan.
    #[test]
    fn fit_is_exact_on_a_synthetic_signal() {
        let period = 0.1;
        let (a0, a, b) = (0.002, [0.01, 0.0, -0.003, 0.0005, 0.0001], [-0.004, 0.001, 0.002, 0.0, -0.0002]);
        let signal = |t: f64| {
            let mut v = a0;
            for h in 0..5 {
                let x = (h + 1) as f64 * TAU / period * (t - 0.3);
                v += a[h] * x.cos() + b[h] * x.sin();
            }
            v
        };
        for jitter in [0.0, 0.3] {
            let t: Vec<f64> = (0..100)
                .map(|i| 0.3 + (i as f64 + jitter * ((i * 7919) % 13) as f64 / 13.0) * period / 100.0)
                .collect();
            let w: Vec<f64> = t.iter().map(|&t| signal(t)).collect();
            let fit = FourierFit::fit(&t, &w, period, 5).unwrap();
            assert!((fit.a0 - a0).abs() < 1e-15);
            for h in 0..5 {
                assert!((fit.a[h] - a[h]).abs() < 1e-14, "a{h}");
                assert!((fit.b[h] - b[h]).abs() < 1e-14, "b{h}");
                assert!((fit.harmonics()[h] - a[h].hypot(b[h])).abs() < 1e-14);
            }
            let ((_, vmax), (_, vmin)) = fit.extrema();
            let dense_max = (0..100000).map(|i| signal(i as f64 * period / 1e5)).fold(f64::MIN, f64::max);
            let dense_min = (0..100000).map(|i| signal(i as f64 * period / 1e5)).fold(f64::MAX, f64::min);
            assert!((vmax - dense_max).abs() < 1e-9 && (vmin - dense_min).abs() < 1e-9);
        }
    }

    #[test]
    fn too_few_samples_is_an_error() {
        let t = [0.0, 0.01, 0.02];
        assert!(matches!(
            FourierFit::fit(&t, &t, 0.1, 5),
            Err(FitError::TooFewSamples { .. })
        ));
    }
}
