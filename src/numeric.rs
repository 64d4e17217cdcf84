//! Small numerical helpers shared by several modules.

/// (time, value) of the largest and of the smallest value of a periodic function over
/// [t0, t0 + period): a scan of `samples` points brackets each extremum, which golden-section search
/// then refines to round-off. `samples` must be fine enough that no two extrema of the same kind fall
/// within two sample spacings.
pub fn periodic_extrema(f: impl Fn(f64) -> f64, t0: f64, period: f64, samples: usize) -> ((f64, f64), (f64, f64)) {
    let h = period / samples as f64;
    let (mut imax, mut imin) = (0, 0);
    let (mut vmax, mut vmin) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..samples {
        let v = f(t0 + i as f64 * h);
        if v > vmax {
            vmax = v;
            imax = i;
        }
        if v < vmin {
            vmin = v;
            imin = i;
        }
    }
    let refine = |i: usize, sign: f64| -> (f64, f64) {
        let (mut a, mut b) = (t0 + (i as f64 - 1.0) * h, t0 + (i as f64 + 1.0) * h);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..60 {
            let c = b - g * (b - a);
            let d = a + g * (b - a);
            if sign * f(c) > sign * f(d) {
                b = d;
            } else {
                a = c;
            }
        }
        let tm = 0.5 * (a + b);
        (tm, f(tm))
    };
    (refine(imax, 1.0), refine(imin, -1.0))
}
