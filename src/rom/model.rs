//! The modal equations of deformable blade element theory (DBET) with assumed modes.
//!
//! # Derivation (Sec. 2a of the paper, redone)
//! In the frame rotating with the root at Omega = alpha_dot e_x, a material point of the strip is at
//! R = r e_y + W e_z (r = y + e, e the root offset), with W = sum phi_k q_k and mass-normalised
//! modes. Its inertial velocity is Omega x R + W_dot e_z = -alpha_dot W e_y + (alpha_dot r + W_dot) e_z, so
//!
//!   T = 1/2 [ alpha_dot^2 (I + sum q_k^2) + 2 alpha_dot sum lambda_k q_dot_k + sum q_dot_k^2 ].
//!
//! **Typo in the paper's eq. 2.6**: it prints alpha_dot sum (2 lambda_k q_k + q_dot_k^2); the cross
//! term is 2 alpha_dot lambda_k q_dot_k (from 2 alpha_dot r W_dot) and q_dot_k^2 is not multiplied
//! by alpha_dot. Only this form gives the paper's own eq. 2.8 through Lagrange's equation:
//!
//!   q_ddot_k + (omega_k^2 - alpha_dot^2) q_k = -alpha_ddot lambda_k + Q_k.
//!
//! The normal acceleration is a_z = alpha_ddot r - alpha_dot^2 W + W_ddot (eq. 2.14), and the 2-D
//! added mass per length m_a = pi rho_f b^2/4 (eq. 2.15) gives, projected on phi_k,
//!
//!   Q_am,k = -alpha_ddot tau_k + alpha_dot^2 sum_j mu_kj q_j - sum_j mu_kj q_ddot_j.
//!
//! **Typos in eqs. 2.16–2.18**: they sum over the free index k itself (sum_k tau_k, sum_k mu_k q_k);
//! the projection gives tau_k alone in 2.16, and a matrix mu_kj summed over a second index j in
//! 2.17–2.18 (diagonal only for a uniform chord).
//!
//! Optionally (not in the paper) the centrifugal tension n(y) alpha_dot^2 adds the potential
//! 1/2 alpha_dot^2 sum S_kj q_k q_j (Southwell stiffening). For motion in the plane of rotation it
//! outweighs the softening: the first mode's net coefficient is S_11 - 1 = +0.193.
//!
//! Collecting terms, with M = I + mu:
//!
//!   M q_ddot + C q_dot + [diag(omega^2) - alpha_dot^2 (I + mu) + alpha_dot^2 S] q
//!     = -alpha_ddot (lambda + tau) + Q_drag(alpha_dot, q_dot),
//!
//! C = diag(2 zeta omega_k) the structural modal damping, Q_drag from [`super::drag`].

use super::beam::{BeamModes, MAX_MODES};
use super::drag::{DragSplit, DragTables};
use super::integrals::{ModalIntegrals, Strip};
use crate::case::{Case, DragVariant};
use crate::kinematics::{FlapState, Kinematics};

/// Names of the modal force terms, in the order of [`ForceTerms::values`]. The first seven are the
/// paper's (Fig. 7 and Sec. 5); the last four complete the balance.
pub const FORCE_NAMES: [&str; 11] = [
    "inertial",
    "centrifugal_softening",
    "rigid_body_drag",
    "aerodynamic_damping",
    "rigid_body_added_mass",
    "added_mass_stiffness",
    "added_mass_inertia",
    "centrifugal_stiffening",
    "structural_damping",
    "elastic",
    "total",
];

/// The modal force terms acting on one mode at one instant (modal units, sqrt(kg) m/s^2), each as
/// it appears on the right of q_ddot_k = sum of terms.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ForceTerms {
    pub values: [f64; 11],
}

/// (omega^2, 2 zeta omega, lambda + tau, I + mu - S, (I + mu)^-1), the last two row-major.
pub(crate) type Coefficients<'a> = (&'a [f64], &'a [f64], &'a [f64], Vec<f64>, &'a [f64]);

/// The DBET model of one case, ready to integrate.
#[derive(Debug, Clone)]
pub struct DbetModel {
    pub n: usize,
    pub modes: BeamModes,
    pub strip: Strip,
    pub integrals: ModalIntegrals,
    pub tables: DragTables,
    pub kinematics: Kinematics,
    pub variant: DragVariant,
    /// 1/2 rho_f C_D.
    pub half_rho_cd: f64,
    pub damping_ratio: f64,
    pub added_mass: bool,
    pub stiffening: bool,
    omega2: [f64; MAX_MODES],
    c_struct: [f64; MAX_MODES],
    /// lambda + tau (tau zero without added mass).
    forcing: [f64; MAX_MODES],
    /// I + mu (row-major), the coefficient of alpha_dot^2 q (softening) and of q_ddot.
    mass: Vec<f64>,
    mass_inv: Vec<f64>,
    /// Southwell stiffening matrix S (zero unless enabled).
    southwell: Vec<f64>,
    /// Normal-force and root-moment coefficients of the added-mass load.
    am_force: AddedMassLoads,
}

#[derive(Debug, Clone, Default)]
struct AddedMassLoads {
    /// int m_a r, int m_a r^2.
    r1: f64,
    r2: f64,
    /// int m_a phi_j, int m_a r phi_j.
    phi: Vec<f64>,
    rphi: Vec<f64>,
}

/// Errors setting up the model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Kinematics(#[from] crate::kinematics::KinematicsError),
    #[error("the ROM's modal mass matrix I + mu is singular")]
    SingularMass,
}

impl DbetModel {
    /// Builds the model of a (validated) case.
    pub fn from_case(case: &Case) -> Result<DbetModel, ModelError> {
        let kin = Kinematics::from_spec(&case.kinematics, &case.base_dir)?;
        let w = &case.wing;
        let ei = w.bending_stiffness(case.rom_youngs_modulus());
        let modes = BeamModes::new(case.rom.modes, w.length, ei, w.mass_per_length());
        let strip = Strip {
            length: w.length,
            chord: w.chord,
            mass_per_length: w.mass_per_length(),
            root_offset: w.root_offset,
            fluid_density: case.fluid.density,
        };
        DbetModel::new(
            modes,
            strip,
            kin,
            case.rom.drag,
            case.fluid.drag_coefficient,
            w.damping_ratio,
            case.rom.added_mass,
            case.rom.centrifugal_stiffening,
        )
    }

    #[allow(clippy::too_many_arguments)]
    pub fn new(
        modes: BeamModes,
        strip: Strip,
        kinematics: Kinematics,
        variant: DragVariant,
        drag_coefficient: f64,
        damping_ratio: f64,
        added_mass: bool,
        stiffening: bool,
    ) -> Result<DbetModel, ModelError> {
        let n = modes.count();
        let integrals = ModalIntegrals::new(&modes, &strip);
        let tables = DragTables::new(&modes, &strip, variant == DragVariant::Exact);
        let am = if added_mass { 1.0 } else { 0.0 };
        let mut omega2 = [0.0; MAX_MODES];
        let mut c_struct = [0.0; MAX_MODES];
        let mut forcing = [0.0; MAX_MODES];
        for k in 0..n {
            omega2[k] = modes.omega[k] * modes.omega[k];
            c_struct[k] = 2.0 * damping_ratio * modes.omega[k];
            forcing[k] = integrals.lambda[k] + am * integrals.tau[k];
        }
        let mut mass = vec![0.0; n * n];
        for k in 0..n {
            for j in 0..n {
                mass[k * n + j] = if k == j { 1.0 } else { 0.0 } + am * integrals.mu[k * n + j];
            }
        }
        let mass_inv = nalgebra::DMatrix::from_row_slice(n, n, &mass)
            .try_inverse()
            .ok_or(ModelError::SingularMass)?;
        let mass_inv: Vec<f64> = (0..n * n).map(|i| mass_inv[(i / n, i % n)]).collect();
        let southwell = if stiffening {
            integrals.southwell.clone()
        } else {
            vec![0.0; n * n]
        };
        // Added-mass loads for the normal force and root moment.
        let ma = am * strip.added_mass_per_length();
        let rule = super::quadrature::SpanRule::new(0.0, strip.length, 64, 8);
        let e = strip.root_offset;
        let am_force = AddedMassLoads {
            r1: rule.integrate(|y| ma * (y + e)),
            r2: rule.integrate(|y| ma * (y + e) * (y + e)),
            phi: (0..n).map(|j| rule.integrate(|y| ma * modes.eval(j, y).0)).collect(),
            rphi: (0..n).map(|j| rule.integrate(|y| ma * (y + e) * modes.eval(j, y).0)).collect(),
        };
        Ok(DbetModel {
            n,
            half_rho_cd: 0.5 * strip.fluid_density * drag_coefficient,
            modes,
            strip,
            integrals,
            tables,
            kinematics,
            variant,
            damping_ratio,
            added_mass,
            stiffening,
            omega2,
            c_struct,
            forcing,
            mass,
            mass_inv,
            southwell,
            am_force,
        })
    }

    /// The matrices of the modal equations, for the fixed-size fast path: omega^2, structural
    /// damping 2 zeta omega, forcing lambda + tau, and row-major (I + mu - S) and (I + mu)^-1.
    pub(crate) fn coefficients(&self) -> Coefficients<'_> {
        let n = self.n;
        let soft = (0..n * n).map(|i| self.mass[i] - self.southwell[i]).collect();
        (&self.omega2[..n], &self.c_struct[..n], &self.forcing[..n], soft, &self.mass_inv)
    }

    /// Modal accelerations q_ddot for the flap state and modal state (q, q_dot).
    #[inline]
    pub fn acceleration(&self, s: &FlapState, q: &[f64], qd: &[f64], qdd: &mut [f64]) {
        let n = self.n;
        let mut drag = [DragSplit::default(); MAX_MODES];
        self.tables.drag(self.variant, self.half_rho_cd, s.alpha_dot, qd, &mut drag[..n]);
        let ad2 = s.alpha_dot * s.alpha_dot;
        let mut rhs = [0.0; MAX_MODES];
        for k in 0..n {
            let mut soft = 0.0;
            for j in 0..n {
                soft += (self.mass[k * n + j] - self.southwell[k * n + j]) * q[j];
            }
            rhs[k] = -s.alpha_ddot * self.forcing[k] - self.omega2[k] * q[k] - self.c_struct[k] * qd[k]
                + ad2 * soft
                + drag[k].rigid
                + drag[k].damping;
        }
        if n == 1 {
            qdd[0] = self.mass_inv[0] * rhs[0];
        } else {
            for k in 0..n {
                let mut a = 0.0;
                for j in 0..n {
                    a += self.mass_inv[k * n + j] * rhs[j];
                }
                qdd[k] = a;
            }
        }
    }

    /// Every modal force term on mode k, given a consistent (q, q_dot, q_ddot).
    pub fn force_terms(&self, s: &FlapState, q: &[f64], qd: &[f64], qdd: &[f64], k: usize) -> ForceTerms {
        let n = self.n;
        let am = if self.added_mass { 1.0 } else { 0.0 };
        let mut drag = [DragSplit::default(); MAX_MODES];
        self.tables.drag(self.variant, self.half_rho_cd, s.alpha_dot, qd, &mut drag[..n]);
        let ad2 = s.alpha_dot * s.alpha_dot;
        let (mut ams, mut ami, mut stiff) = (0.0, 0.0, 0.0);
        for j in 0..n {
            let mu = am * self.integrals.mu[k * n + j];
            ams += ad2 * mu * q[j];
            ami -= mu * qdd[j];
            stiff -= ad2 * self.southwell[k * n + j] * q[j];
        }
        let mut v = [
            -s.alpha_ddot * self.integrals.lambda[k],
            ad2 * q[k],
            drag[k].rigid,
            drag[k].damping,
            -s.alpha_ddot * am * self.integrals.tau[k],
            ams,
            ami,
            stiff,
            -self.c_struct[k] * qd[k],
            -self.omega2[k] * q[k],
            0.0,
        ];
        v[10] = v[..10].iter().sum();
        ForceTerms { values: v }
    }

    /// Body-frame normal force (N) and moment about the rotation axis (N m) of the air on the
    /// wing: drag plus added mass.
    pub fn fluid_loads(&self, s: &FlapState, q: &[f64], qd: &[f64], qdd: &[f64]) -> (f64, f64) {
        let n = self.n;
        let mut drag = [DragSplit::default(); MAX_MODES + 2];
        self.tables
            .drag(self.variant, self.half_rho_cd, s.alpha_dot, qd, &mut drag[..n + 2]);
        let a = &self.am_force;
        let ad2 = s.alpha_dot * s.alpha_dot;
        // f_am(y) = -m_a (alpha_ddot r - alpha_dot^2 W + W_ddot)
        let mut fz = -s.alpha_ddot * a.r1;
        let mut mx = -s.alpha_ddot * a.r2;
        for j in 0..n {
            fz += (ad2 * q[j] - qdd[j]) * a.phi[j];
            mx += (ad2 * q[j] - qdd[j]) * a.rphi[j];
        }
        fz += drag[n].rigid + drag[n].damping;
        mx += drag[n + 1].rigid + drag[n + 1].damping;
        (fz, mx)
    }

    /// W_tip = sum phi_k(L) q_k.
    #[inline]
    pub fn tip_deflection(&self, q: &[f64]) -> f64 {
        (0..self.n).map(|k| self.integrals.tip[k] * q[k]).sum()
    }

    /// In-vacuo natural frequencies, Hz.
    pub fn natural_frequencies_hz(&self) -> Vec<f64> {
        self.modes.omega.iter().map(|w| w / std::f64::consts::TAU).collect()
    }

    /// Natural frequencies in air from the undamped, non-rotating problem
    /// (I + mu) q_ddot + diag(omega^2) q = 0; for one mode eq. 5.5, omega^2 / (1 + mu).
    pub fn in_air_frequencies_hz(&self) -> Vec<f64> {
        let n = self.n;
        // Symmetric generalised problem K x = w^2 M x via Cholesky of M (SPD).
        let m = nalgebra::DMatrix::from_row_slice(n, n, &self.mass);
        let k = nalgebra::DMatrix::from_fn(n, n, |i, j| if i == j { self.omega2[i] } else { 0.0 });
        let Some(chol) = m.cholesky() else {
            return self.natural_frequencies_hz();
        };
        let l = chol.l();
        let linv = l.clone().try_inverse().unwrap_or_else(|| nalgebra::DMatrix::identity(n, n));
        let c = &linv * k * linv.transpose();
        let mut w2: Vec<f64> = nalgebra::SymmetricEigen::new(c).eigenvalues.iter().copied().collect();
        w2.sort_by(f64::total_cmp);
        w2.iter().map(|w| w.max(0.0).sqrt() / std::f64::consts::TAU).collect()
    }

    /// Initial modal velocities: zero for the rigid-motion start; for a start at rest, the
    /// projection of -alpha_dot(0) r on the modes, q_dot_k = -alpha_dot(0) lambda_k (the nearest the
    /// truncated basis comes to an undeformed wing at rest while its root already moves).
    pub fn initial_velocity(&self, rest: bool) -> [f64; MAX_MODES] {
        let mut qd = [0.0; MAX_MODES];
        if rest {
            let ad = self.kinematics.at(0.0).alpha_dot;
            for k in 0..self.n {
                qd[k] = -ad * self.integrals.lambda[k];
            }
        }
        qd
    }

    /// A bound on the fastest rate in the modal equations (rad/s), for choosing sub-steps: the
    /// largest vacuum frequency (I + mu only lowers it), the centrifugal terms at the largest flap
    /// rate, and the aerodynamic damping rate.
    pub fn stiffness_rate_bound(&self) -> f64 {
        let n = self.n;
        let period = self.kinematics.period();
        let ad_max = (0..256)
            .map(|i| self.kinematics.at(period * i as f64 / 256.0).alpha_dot.abs())
            .fold(0.0, f64::max)
            * 1.05;
        let w_max = self.omega2[..n].iter().copied().fold(0.0, f64::max);
        let s_max = (0..n * n).map(|i| self.southwell[i].abs()).fold(0.0, f64::max) * n as f64;
        let mu_max = 1.0 + (0..n * n).map(|i| self.mass[i].abs()).fold(0.0, f64::max) * n as f64;
        let psi_max: f64 = (0..n * n).map(|i| self.integrals.psi[i].abs()).fold(0.0, f64::max) * n as f64;
        let damp = 2.0 * self.half_rho_cd * ad_max * psi_max * 2.0
            + self.c_struct[..n].iter().copied().fold(0.0, f64::max);
        (w_max + ad_max * ad_max * (s_max + mu_max)).sqrt() + damp
    }
}
