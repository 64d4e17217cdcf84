//! The modal equations specialised to a compile-time number of modes N, for the integrator's hot
//! loop: the same arithmetic as [`DbetModel::acceleration`], on fixed-size arrays copied out of the
//! model once, so the one-mode ROM costs a few tens of instructions per evaluation. Drag with a
//! sign change along the span falls back to the general piecewise evaluation.

use super::drag::DragSplit;
use super::model::DbetModel;
use crate::case::DragVariant;
use crate::kinematics::FlapState;

/// Fixed-size copy of the model's coefficients.
pub struct FixedModel<'a, const N: usize> {
    model: &'a DbetModel,
    omega2: [f64; N],
    c_struct: [f64; N],
    forcing: [f64; N],
    soft: [[f64; N]; N],
    kappa: [f64; N],
    mass_inv: [[f64; N]; N],
    gamma: [f64; N],
    psi: [[f64; N]; N],
    /// Quadratic drag coefficients c[k][i][j] (i <= j, off-diagonal doubled), exact variant only.
    quad: Option<Box<[[[f64; N]; N]; N]>>,
    half_rho_cd: f64,
    variant: DragVariant,
}

impl<'a, const N: usize> FixedModel<'a, N> {
    pub fn new(model: &'a DbetModel) -> FixedModel<'a, N> {
        assert_eq!(model.n, N, "fixed-size model of the wrong size");
        let (omega2, c_struct, forcing, soft, minv, kappa) = model.coefficients();
        let (g, p, c, pairs, exact) = model.aero.full_constants();
        let arr = |v: &[f64]| -> [f64; N] { std::array::from_fn(|k| v[k]) };
        let mat = |v: &[f64]| -> [[f64; N]; N] { std::array::from_fn(|k| std::array::from_fn(|j| v[k * N + j])) };
        let quad = (exact && model.variant == DragVariant::Exact).then(|| {
            let mut q = Box::new([[[0.0; N]; N]; N]);
            for (k, qk) in q.iter_mut().enumerate() {
                let mut idx = 0;
                for i in 0..N {
                    for j in i..N {
                        qk[i][j] = if i == j { 1.0 } else { 2.0 } * c[k * pairs + idx];
                        idx += 1;
                    }
                }
            }
            q
        });
        FixedModel {
            model,
            omega2: arr(omega2),
            c_struct: arr(c_struct),
            forcing: arr(forcing),
            soft: mat(&soft),
            kappa: arr(kappa),
            mass_inv: mat(minv),
            gamma: arr(g),
            psi: mat(p),
            quad,
            half_rho_cd: model.half_rho_cd,
            variant: model.variant,
        }
    }

    /// Modal drag forces (rigid-body drag + aerodynamic damping).
    #[inline(always)]
    fn drag(&self, alpha_dot: f64, qd: &[f64; N]) -> [f64; N] {
        let mut out = [0.0; N];
        if self.half_rho_cd == 0.0 {
            return out;
        }
        // The inline fast path is for the paper's one mode; with several modes the general
        // evaluation finds the zeros once and takes its own fast path when there are none.
        let uniform = match self.variant {
            DragVariant::Global => Some(if alpha_dot > 0.0 { 1.0 } else if alpha_dot < 0.0 { -1.0 } else { 0.0 }),
            _ if N == 1 => self.model.aero.uniform_sign(alpha_dot, qd),
            _ => None,
        };
        match uniform {
            Some(sgn) => {
                let c = -self.half_rho_cd * sgn;
                for k in 0..N {
                    let mut v = alpha_dot * alpha_dot * self.gamma[k];
                    for j in 0..N {
                        v += 2.0 * alpha_dot * qd[j] * self.psi[k][j];
                    }
                    if let Some(q) = &self.quad {
                        for i in 0..N {
                            for j in i..N {
                                v += qd[i] * qd[j] * q[k][i][j];
                            }
                        }
                    }
                    out[k] = c * v;
                }
            }
            None => {
                let mut split = [DragSplit::default(); N];
                self.model.aero.drag(self.variant, self.half_rho_cd, alpha_dot, qd, &mut split);
                for k in 0..N {
                    out[k] = split[k].rigid + split[k].damping;
                }
            }
        }
        out
    }

    /// q_ddot for the flap state and modal state.
    #[inline(always)]
    pub fn acceleration(&self, s: &FlapState, q: &[f64; N], qd: &[f64; N]) -> [f64; N] {
        let drag = self.drag(s.alpha_dot, qd);
        let ad2 = s.alpha_dot * s.alpha_dot;
        let mut rhs = [0.0; N];
        for k in 0..N {
            let mut soft = self.kappa[k];
            for j in 0..N {
                soft += self.soft[k][j] * q[j];
            }
            rhs[k] = -s.alpha_ddot * self.forcing[k] - self.omega2[k] * q[k] - self.c_struct[k] * qd[k] + ad2 * soft + drag[k];
        }
        let mut a = [0.0; N];
        for k in 0..N {
            for j in 0..N {
                a[k] += self.mass_inv[k][j] * rhs[j];
            }
        }
        a
    }
}
