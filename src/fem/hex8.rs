//! The 8-node total-Lagrangian brick with enhanced assumed strain (incompatible modes).
//!
//! # Formulation
//! Reference coordinates `X`, displacements `u`, trilinear shape functions `N_a(ξ)` on `[-1, 1]³`.
//! The deformation gradient is enhanced (Simo & Armero 1992, IJNME 33:1413; the 9-mode incompatible-mode
//! brick of Wilson/Taylor, the idea behind Abaqus C3D8I):
//!
//! ```text
//!   F = I + Σ_a u_a ⊗ ∇_X N_a + Σ_k α_k ⊗ G̃_k,     G̃_k(ξ) = (j₀ / j(ξ)) J₀⁻ᵀ (ξ_k e_k),  k = 1..3
//! ```
//! with `J = ∂X/∂ξ`, `j = det J`, and `J₀`, `j₀` evaluated at the element centroid (Taylor's
//! correction: `∫ G̃_k dV = j₀ J₀⁻ᵀ ∫ ξ_k e_k dξ = 0` on *any* shape, which is what makes the distorted
//! patch test pass). The nine parameters `α` (three vectors `α_k`) are element-internal.
//!
//! Green–Lagrange strain `E = (FᵀF − I)/2`, second Piola–Kirchhoff stress `S(E)` from a [`Material`].
//! Element residuals (2×2×2 Gauss quadrature in the reference configuration):
//!
//! ```text
//!   f_d = ∫ B_dᵀ S dV,   f_α = ∫ B_αᵀ S dV = 0 (element equilibrium of the enhanced field),
//!   δE = sym(Fᵀ δF),     B columns: δF = e_i ⊗ ∇N_a (displacement) or e_i ⊗ G̃_k (enhanced)
//! ```
//! For a given `u` the element first solves `f_α(u, α) = 0` by a local Newton iteration (warm-started from
//! the stored `α`), then returns the statically condensed residual and consistent tangent
//!
//! ```text
//!   f = f_d − K_dα K_αα⁻¹ f_α,       K = K_dd − K_dα K_αα⁻¹ K_αd,
//!   K_xy = ∫ B_xᵀ ℂ B_y dV + ∫ (g_xᵀ S g_y) I dV      (material + geometric part)
//! ```
//! so `K` is the exact derivative of `f(u) = f_d(u, α(u))`. The local iteration stops when `|f_α|`
//! reaches the round-off of the terms it sums, so `f` is a converged function of `u` (the tangent test
//! against finite differences relies on it).
//!
//! For Newton iterations of a global analysis, [`internal_force_tangent_linearised`] replaces the local
//! iteration by the one-step update of Simo & Armero (1992, Box 2): from the linearisation stored at the
//! element's previous evaluation (`f_α`, `K_αα⁻¹`, `K_αd` at `u_prev`),
//!
//! ```text
//!   α ← α − K_αα⁻¹ (f_α + K_αd (u − u_prev)),
//! ```
//! then one pass gives `f`, `K` and the new `f_α ≠ 0`. (A force-only pass, for a global iteration that
//! reuses its factorization, keeps the blocks of the last full pass and condenses with them,
//! `f = f_d − (K_αα⁻¹ K_αd)ᵀ f_α`: modified Newton with the Jacobian the factorization was made from,
//! ≈ 1/5 of the cost of a pass with the tangent.) Together with the global correction this is exactly
//! Newton's method on the coupled equations `(f_d, f_α) = 0` (quadratic convergence kept), provided the
//! caller's convergence test includes `|f_α|` ([`ElementOutput::enhanced_residual`]). The element geometry
//! (gradients, enhanced gradients, dV per Gauss point) is likewise computed once ([`ElementGeometry`]). `E` is evaluated as `(H + Hᵀ + HᵀH)/2` from `H = F − I`,
//! which keeps ~1e-6 strains in a thin wing accurate. The consistent mass uses the compatible shape
//! functions: `M_ab = ∫ ρ N_a N_b dV I` (3×3×3 Gauss, exact).
//!
//! For St. Venant–Kirchhoff ([`Material::lame`]) the material blocks are formed in closed form,
//! `B(g)ᵀ ℂ B(ĝ) = λ (F g)(F ĝ)ᵀ + μ (F ĝ)(F g)ᵀ + μ (g·ĝ) F Fᵀ` for `δF = e_i ⊗ g, e_j ⊗ ĝ`, and the force
//! as `f_a = F S ∇N_a dV`, instead of through the 6 × 24 `B` and the 6 × 6 `ℂ` (about half the cost of
//! an evaluation with tangent; equal to round-off, `tests/fem_element.rs`).
//! The condensed pass with these blocks runs in an element-batched SIMD kernel (`hex8/batch.rs`: [`LANES`]
//! elements at once, one per lane, bitwise equal to the single-element path).
//!
//! Known limits: the 9-mode element is stiff on coarse meshes of very thin curved or tapered plates
//! (the Sze–Liu–Lo slit annular plate is 4 % stiff on the published 10 × 80 mesh, < 1 % on 20 × 160);
//! St. Venant–Kirchhoff is unsuitable for large compressive strains; no hourglass control is needed at
//! these strains, but EAS bricks are known to show spurious instabilities under very large compression.
//!
//! [`Formulation::Full`] drops the enhanced field: the plain fully integrated trilinear brick, which
//! shear-locks in bending and is kept only for comparison.

use super::material::{Material, Tangent, Voigt};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use thiserror::Error;

mod batch;
pub use batch::{up as packed_index, PackedTangent, LANES, N_UP as PACKED_LEN};
pub(crate) use batch::{condensed_batch, Lane};

/// Reference coordinates `ξ` of the eight nodes (Abaqus / VTK / Gmsh order).
pub const NODE_XI: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// Local node lists of the six faces, each ordered counter-clockwise seen from outside (so that
/// `∂x/∂s × ∂x/∂t` is the outward normal): ζ=−1, ζ=+1, η=−1, ξ=+1, η=+1, ξ=−1.
pub const FACES: [[usize; 4]; 6] =
    [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]];

/// Element residual vector (24 = 8 nodes × 3, node-major).
pub type ElemVec = SVector<f64, 24>;
/// Element tangent (24 × 24).
pub type ElemMat = SMatrix<f64, 24, 24>;
/// The nine enhanced-strain parameters of one element.
pub type Enhanced = SVector<f64, 9>;

/// Which brick to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Formulation {
    /// Enhanced assumed strain / incompatible modes with the centroid-Jacobian correction (default).
    #[default]
    Enhanced,
    /// Plain fully integrated trilinear brick (locks in bending; for comparison only).
    Full,
}

/// Failure of an element evaluation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ElementError {
    /// The Jacobian determinant is not positive at a Gauss point: the element is inverted or degenerate.
    #[error("non-positive Jacobian determinant {det:.3e} at Gauss point {gauss_point}")]
    NonPositiveJacobian {
        /// Gauss point index 0..8.
        gauss_point: usize,
        /// Determinant found.
        det: f64,
    },
    /// The enhanced-strain block became singular (extreme distortion).
    #[error("singular enhanced-strain stiffness")]
    SingularEnhanced,
    /// The local enhanced-strain equilibrium did not converge.
    #[error("enhanced-strain local iteration did not converge (relative residual {0:.3e})")]
    LocalNoConvergence(f64),
}

/// Output of one element evaluation; reused between calls to avoid allocation.
#[derive(Debug, Clone)]
pub struct ElementOutput {
    /// Condensed internal force.
    pub f: ElemVec,
    /// Condensed consistent tangent.
    pub k: ElemMat,
    /// Stored strain energy of the element.
    pub energy: f64,
    /// `|f_α|²` left at this evaluation (N²): round-off after the local iteration, the Newton remainder
    /// after the one-step update of [`internal_force_tangent_linearised`].
    pub enhanced_residual: f64,
}

impl Default for ElementOutput {
    fn default() -> Self {
        Self { f: ElemVec::zeros(), k: ElemMat::zeros(), energy: 0.0, enhanced_residual: 0.0 }
    }
}

const G: f64 = 0.577_350_269_189_625_8; // 1/sqrt(3)

/// Trilinear shape functions and their ξ-derivatives.
#[inline]
pub fn shape(xi: [f64; 3]) -> ([f64; 8], [[f64; 3]; 8]) {
    let mut n = [0.0; 8];
    let mut dn = [[0.0; 3]; 8];
    for a in 0..8 {
        let [xa, ya, za] = NODE_XI[a];
        let (p, q, r) = (1.0 + xa * xi[0], 1.0 + ya * xi[1], 1.0 + za * xi[2]);
        n[a] = 0.125 * p * q * r;
        dn[a] = [0.125 * xa * q * r, 0.125 * ya * p * r, 0.125 * za * p * q];
    }
    (n, dn)
}

#[inline]
fn gauss_point(g: usize) -> [f64; 3] {
    [NODE_XI[g][0] * G, NODE_XI[g][1] * G, NODE_XI[g][2] * G]
}

/// Jacobian `J_ij = ∂X_i/∂ξ_j`.
#[inline]
fn jacobian(x0: &[[f64; 3]; 8], dn: &[[f64; 3]; 8]) -> Matrix3<f64> {
    let mut j = Matrix3::zeros();
    for a in 0..8 {
        for i in 0..3 {
            for k in 0..3 {
                j[(i, k)] += x0[a][i] * dn[a][k];
            }
        }
    }
    j
}

/// Voigt column of δE for δF = e_i ⊗ g.
#[inline]
fn b_col(f: &Matrix3<f64>, i: usize, g: &Vector3<f64>) -> Voigt {
    let (f0, f1, f2) = (f[(i, 0)], f[(i, 1)], f[(i, 2)]);
    Voigt::from_column_slice(&[
        f0 * g[0],
        f1 * g[1],
        f2 * g[2],
        f0 * g[1] + f1 * g[0],
        f1 * g[2] + f2 * g[1],
        f2 * g[0] + f0 * g[2],
    ])
}

/// Green–Lagrange strain from the displacement gradient `H = F − I`, as `E = (H + Hᵀ + HᵀH)/2`: this
/// avoids the cancellation in `FᵀF − I`, which would put a round-off floor of ~1e-16 absolute on strains
/// that are themselves ~1e-6 in a thin wing at small load.
#[inline]
fn green_strain(h: &Matrix3<f64>) -> Voigt {
    let c = h.transpose() * h;
    Voigt::from_column_slice(&[
        h[(0, 0)] + 0.5 * c[(0, 0)],
        h[(1, 1)] + 0.5 * c[(1, 1)],
        h[(2, 2)] + 0.5 * c[(2, 2)],
        h[(0, 1)] + h[(1, 0)] + c[(0, 1)],
        h[(1, 2)] + h[(2, 1)] + c[(1, 2)],
        h[(2, 0)] + h[(0, 2)] + c[(2, 0)],
    ])
}

#[inline]
fn voigt_to_mat(s: &Voigt) -> Matrix3<f64> {
    Matrix3::new(s[0], s[3], s[5], s[3], s[1], s[4], s[5], s[4], s[2])
}

/// Per-Gauss-point geometry: compatible gradients, enhanced gradients, weight × det J.
#[derive(Debug, Clone)]
struct GpGeom {
    g: [Vector3<f64>; 8],
    gt: [Vector3<f64>; 3],
    dv: f64,
}

fn geometry(x0: &[[f64; 3]; 8]) -> Result<[GpGeom; 8], ElementError> {
    let (_, dn0) = shape([0.0; 3]);
    let j0 = jacobian(x0, &dn0);
    let det0 = j0.determinant();
    if !(det0 > 0.0) {
        return Err(ElementError::NonPositiveJacobian { gauss_point: 8, det: det0 });
    }
    let j0inv = j0.try_inverse().ok_or(ElementError::NonPositiveJacobian { gauss_point: 8, det: det0 })?;
    let mut out: [GpGeom; 8] = std::array::from_fn(|_| GpGeom {
        g: [Vector3::zeros(); 8],
        gt: [Vector3::zeros(); 3],
        dv: 0.0,
    });
    for (gp, geo) in out.iter_mut().enumerate() {
        let xi = gauss_point(gp);
        let (_, dn) = shape(xi);
        let j = jacobian(x0, &dn);
        let det = j.determinant();
        if !(det > 0.0) || !det.is_finite() {
            return Err(ElementError::NonPositiveJacobian { gauss_point: gp, det });
        }
        let jinv = j.try_inverse().ok_or(ElementError::NonPositiveJacobian { gauss_point: gp, det })?;
        for a in 0..8 {
            let d = Vector3::new(dn[a][0], dn[a][1], dn[a][2]);
            geo.g[a] = jinv.transpose() * d;
        }
        for k in 0..3 {
            // (j0/j) J0^{-T} (ξ_k e_k) = (j0/j) ξ_k (row k of J0^{-1})
            let row = j0inv.row(k).transpose();
            geo.gt[k] = row * (det0 / det * xi[k]);
        }
        geo.dv = det; // Gauss weights are all 1 for the 2-point rule
    }
    Ok(out)
}

/// The reference geometry of one element at its eight Gauss points (shape-function gradients, enhanced
/// gradients, dV), computed once and reused by every evaluation.
#[derive(Debug, Clone)]
pub struct ElementGeometry([GpGeom; 8]);

impl ElementGeometry {
    /// Geometry of the element with reference nodes `x0`; fails for a non-positive Jacobian.
    pub fn new(x0: &[[f64; 3]; 8]) -> Result<Self, ElementError> {
        geometry(x0).map(ElementGeometry)
    }
}

/// The linearisation of an element's enhanced-strain equilibrium at its last evaluation, for the one-step
/// update of α (module notes). Invalid until the first evaluation, and after [`Self::invalidate`].
#[derive(Debug, Clone)]
pub struct EnhancedLinearisation {
    valid: bool,
    u: [[f64; 3]; 8],
    fa: SVector<f64, 9>,
    kaa_inv: SMatrix<f64, 9, 9>,
    kaa_inv_kad: SMatrix<f64, 9, 24>,
}

impl Default for EnhancedLinearisation {
    fn default() -> Self {
        Self { valid: false, u: [[0.0; 3]; 8], fa: SVector::zeros(), kaa_inv: SMatrix::zeros(), kaa_inv_kad: SMatrix::zeros() }
    }
}

impl EnhancedLinearisation {
    /// Forgets the stored linearisation (after α was set from outside): the next evaluation iterates
    /// locally to convergence.
    pub fn invalidate(&mut self) {
        self.valid = false;
    }
}

struct Sums {
    fd: ElemVec,
    fa: SVector<f64, 9>,
    kdd: ElemMat,
    kda: SMatrix<f64, 24, 9>,
    kaa: SMatrix<f64, 9, 9>,
    energy: f64,
    /// magnitude of the terms summed into f_α (its round-off scale)
    fa_scale: f64,
}

#[allow(clippy::too_many_arguments)]
fn integrate(
    geo: &[GpGeom; 8],
    u: &[[f64; 3]; 8],
    alpha: &Enhanced,
    mat: &dyn Material,
    enhanced: bool,
    want_d: bool,
    want_kdd: bool,
    want_ka: bool,
) -> Sums {
    let mut s = Sums {
        fd: ElemVec::zeros(),
        fa: SVector::zeros(),
        kdd: ElemMat::zeros(),
        kda: SMatrix::zeros(),
        kaa: SMatrix::zeros(),
        energy: 0.0,
        fa_scale: 0.0,
    };
    // isotropic fast path of the tangent (module notes): B(g)ᵀ ℂ B(ĝ) = λ (F g)(F ĝ)ᵀ + μ (F ĝ)(F g)ᵀ
    // + μ (g·ĝ) F Fᵀ for δF = e_i ⊗ g, e_j ⊗ ĝ
    let lame = mat.lame();
    for gp in geo.iter() {
        let mut hgrad = Matrix3::zeros();
        for a in 0..8 {
            let ua = Vector3::new(u[a][0], u[a][1], u[a][2]);
            hgrad += ua * gp.g[a].transpose();
        }
        if enhanced {
            for k in 0..3 {
                let ak = Vector3::new(alpha[3 * k], alpha[3 * k + 1], alpha[3 * k + 2]);
                hgrad += ak * gp.gt[k].transpose();
            }
        }
        let e = green_strain(&hgrad);
        let f = hgrad + Matrix3::identity();
        let (st, c): (Voigt, Tangent) = mat.stress_tangent(&e);
        // St. Venant–Kirchhoff: W = ½ S·E
        s.energy += if lame.is_some() { 0.5 * st.dot(&e) } else { mat.energy(&e) } * gp.dv;
        let smat = voigt_to_mat(&st);
        let stdv = st * gp.dv;
        let cdv = if lame.is_some() { Tangent::zeros() } else { c * gp.dv };
        // the round-off scale of f_α is only needed by the local iteration (no displacement part)
        let cmax = if want_d { 0.0 } else { c.amax() * gp.dv };
        let mut ba = SMatrix::<f64, 6, 9>::zeros();
        if enhanced && !want_ka && want_d && lame.is_some() {
            // force only (the blocks come from an earlier evaluation): f_α,k = F S G̃_k dV, as f_d below
            for k in 0..3 {
                let v = f * (smat * gp.gt[k]) * gp.dv;
                for i in 0..3 {
                    s.fa[3 * k + i] += v[i];
                }
            }
        } else if enhanced {
            for k in 0..3 {
                for i in 0..3 {
                    ba.set_column(3 * k + i, &b_col(&f, i, &gp.gt[k]));
                }
            }
            s.fa += ba.transpose() * stdv;
            // round-off scale of f_α: |B_α| (|S| + |ℂ| |H| (1 + |H|)) dV — the second term is the size of
            // the stress round-off when large rotations cancel in E (a rigid rotation has S = 0 exactly)
            if !want_d {
                let hm = hgrad.amax();
                s.fa_scale += ba.amax() * (stdv.amax() + cmax * hm * (1.0 + hm));
            }
            if let Some((lam, mu)) = lame {
                let p: [Vector3<f64>; 3] = std::array::from_fn(|k| f * gp.gt[k]);
                let ffdv = f * f.transpose() * (mu * gp.dv);
                for k in 0..3 {
                    for l in 0..3 {
                        iso_block(&mut s.kaa, 3 * k, 3 * l, &p[k], &p[l], lam * gp.dv, mu * gp.dv, gp.gt[k].dot(&gp.gt[l]), &ffdv);
                    }
                }
            } else {
                let cba = cdv * ba;
                s.kaa += ba.transpose() * cba;
            }
            for k in 0..3 {
                let sg = smat * gp.gt[k];
                for l in 0..3 {
                    let geo_kl = gp.gt[l].dot(&sg) * gp.dv;
                    for i in 0..3 {
                        s.kaa[(3 * k + i, 3 * l + i)] += geo_kl;
                    }
                }
            }
        }
        if let (true, Some((lam, mu))) = (want_d, lame) {
            // fast path: f_a = F (S ∇N_a) dV (= B_aᵀ S dV) without forming B
            let sg: [Vector3<f64>; 8] = std::array::from_fn(|a| smat * gp.g[a]);
            for a in 0..8 {
                let fa = f * sg[a] * gp.dv;
                for i in 0..3 {
                    s.fd[3 * a + i] += fa[i];
                }
            }
            {
                let (ldv, mdv) = (lam * gp.dv, mu * gp.dv);
                let p: [Vector3<f64>; 8] = std::array::from_fn(|a| f * gp.g[a]);
                let ffdv = f * f.transpose() * mdv;
                if want_kdd {
                    // upper triangle of node blocks, as below
                    for b in 0..8 {
                        for a in 0..=b {
                            iso_block(&mut s.kdd, 3 * a, 3 * b, &p[a], &p[b], ldv, mdv, gp.g[a].dot(&gp.g[b]), &ffdv);
                            let geo_ab = gp.g[b].dot(&sg[a]) * gp.dv;
                            for j in 0..3 {
                                s.kdd[(3 * a + j, 3 * b + j)] += geo_ab;
                            }
                        }
                    }
                }
                if enhanced && want_ka {
                    let pt: [Vector3<f64>; 3] = std::array::from_fn(|k| f * gp.gt[k]);
                    for a in 0..8 {
                        for k in 0..3 {
                            iso_block(&mut s.kda, 3 * a, 3 * k, &p[a], &pt[k], ldv, mdv, gp.g[a].dot(&gp.gt[k]), &ffdv);
                            let geo_ak = gp.gt[k].dot(&sg[a]) * gp.dv;
                            for i in 0..3 {
                                s.kda[(3 * a + i, 3 * k + i)] += geo_ak;
                            }
                        }
                    }
                }
            }
        } else if want_d {
            let mut bd = SMatrix::<f64, 6, 24>::zeros();
            for a in 0..8 {
                for i in 0..3 {
                    bd.set_column(3 * a + i, &b_col(&f, i, &gp.g[a]));
                }
            }
            s.fd += bd.transpose() * stdv;
            let sg: [Vector3<f64>; 8] = std::array::from_fn(|a| smat * gp.g[a]);
            let cbd = cdv * bd;
            if want_kdd {
                // upper triangle of node blocks only (K_dd is symmetric; the lower one is filled by
                // `condensed`): material part B_aᵀ ℂ B_b plus geometric part (∇N_a·S∇N_b) I
                for b in 0..8 {
                    let cb = cbd.fixed_columns::<3>(3 * b);
                    for a in 0..=b {
                        let blk = bd.fixed_columns::<3>(3 * a).transpose() * cb;
                        let geo_ab = gp.g[b].dot(&sg[a]) * gp.dv;
                        for j in 0..3 {
                            for i in 0..3 {
                                s.kdd[(3 * a + i, 3 * b + j)] += blk[(i, j)];
                            }
                            s.kdd[(3 * a + j, 3 * b + j)] += geo_ab;
                        }
                    }
                }
            }
            if enhanced && want_ka {
                s.kda += cbd.transpose() * ba;
                for a in 0..8 {
                    for k in 0..3 {
                        let geo_ak = gp.gt[k].dot(&sg[a]) * gp.dv;
                        for i in 0..3 {
                            s.kda[(3 * a + i, 3 * k + i)] += geo_ak;
                        }
                    }
                }
            }
        }
    }
    s
}

/// Adds the isotropic material block `λ p q̂ᵀ + μ q̂ pᵀ + (g·ĝ) μF Fᵀ` at rows `r0..r0+3`, columns
/// `c0..c0+3` (`p = F g`, `q̂ = F ĝ`, `ffdv = μ dV F Fᵀ`, `ldv = λ dV`, `mdv = μ dV`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn iso_block<const R: usize, const C: usize>(
    k: &mut SMatrix<f64, R, C>,
    r0: usize,
    c0: usize,
    p: &Vector3<f64>,
    q: &Vector3<f64>,
    ldv: f64,
    mdv: f64,
    gg: f64,
    ffdv: &Matrix3<f64>,
) {
    for j in 0..3 {
        let (lq, mp) = (ldv * q[j], mdv * p[j]);
        for i in 0..3 {
            k[(r0 + i, c0 + j)] += p[i] * lq + q[i] * mp + gg * ffdv[(i, j)];
        }
    }
}

/// Condensed internal force and consistent tangent of one element at displacement `u`.
///
/// `alpha` holds the enhanced parameters: it is used as the starting guess of the local equilibrium
/// iteration and overwritten with the converged values (ignored for [`Formulation::Full`]).
pub fn internal_force_tangent(
    x0: &[[f64; 3]; 8],
    u: &[[f64; 3]; 8],
    alpha: &mut Enhanced,
    mat: &dyn Material,
    form: Formulation,
    out: &mut ElementOutput,
) -> Result<(), ElementError> {
    let geo = ElementGeometry::new(x0)?;
    internal_force_tangent_geo(&geo, u, alpha, mat, form, out)
}

/// [`internal_force_tangent`] with the element geometry computed beforehand (identical result).
pub fn internal_force_tangent_geo(
    geo: &ElementGeometry,
    u: &[[f64; 3]; 8],
    alpha: &mut Enhanced,
    mat: &dyn Material,
    form: Formulation,
    out: &mut ElementOutput,
) -> Result<(), ElementError> {
    let mut lin = EnhancedLinearisation::default();
    internal_force_tangent_linearised(geo, u, alpha, &mut lin, mat, form, true, out)
}

/// Condensed internal force (and, if `want_tangent`, the consistent tangent; otherwise `out.k` is left
/// as it was) with the one-step update of α from the stored linearisation `lin` when it is valid, the
/// converged local iteration otherwise (module notes). `lin` is updated to the new evaluation. Without
/// the tangent (and a valid `lin`, St. Venant–Kirchhoff) the blocks `K_αα⁻¹`, `K_αα⁻¹ K_αd` of the last
/// full evaluation are kept and used for the condensation (see `force_only`): a global iteration that
/// reuses a factorization is then modified Newton on the coupled `(u, α)` equations with one Jacobian.
#[allow(clippy::too_many_arguments)]
pub fn internal_force_tangent_linearised(
    geo: &ElementGeometry,
    u: &[[f64; 3]; 8],
    alpha: &mut Enhanced,
    lin: &mut EnhancedLinearisation,
    mat: &dyn Material,
    form: Formulation,
    want_tangent: bool,
    out: &mut ElementOutput,
) -> Result<(), ElementError> {
    match prepare(geo, u, alpha, lin, mat, form, want_tangent, out) {
        Prepared::Done(r) => r,
        Prepared::Condense => condensed(geo, u, alpha, lin, mat, want_tangent, out),
    }
}

/// What an evaluation still needs after [`prepare`].
pub(crate) enum Prepared {
    /// Finished (force-only pass, plain brick, or failed).
    Done(Result<(), ElementError>),
    /// α is set (one-step update or converged local iteration): the condensed pass at (u, α) remains,
    /// [`condensed`] or, batched, [`condensed_batch`].
    Condense,
}

/// The first part of [`internal_force_tangent_linearised`]: the update of α, and the whole evaluation
/// when no condensed pass with `K_αα⁻¹` is needed.
#[allow(clippy::too_many_arguments)]
pub(crate) fn prepare(
    geo: &ElementGeometry,
    u: &[[f64; 3]; 8],
    alpha: &mut Enhanced,
    lin: &mut EnhancedLinearisation,
    mat: &dyn Material,
    form: Formulation,
    want_tangent: bool,
    out: &mut ElementOutput,
) -> Prepared {
    let geo = &geo.0;
    let enhanced = form == Formulation::Enhanced;
    if !enhanced {
        let s = integrate(geo, u, alpha, mat, false, true, want_tangent, false);
        out.f = s.fd;
        if want_tangent {
            out.k = s.kdd;
            mirror_upper(&mut out.k);
        }
        out.energy = s.energy;
        out.enhanced_residual = 0.0;
        return Prepared::Done(Ok(()));
    }
    if lin.valid {
        let du = SVector::<f64, 24>::from_fn(|k, _| u[k / 3][k % 3] - lin.u[k / 3][k % 3]);
        *alpha -= lin.kaa_inv * lin.fa + lin.kaa_inv_kad * du;
        if !want_tangent && mat.lame().is_some() {
            return Prepared::Done(force_only(geo, u, alpha, lin, mat, out));
        }
        lin.valid = false;
        return Prepared::Condense;
    }
    // local Newton on f_α(u, α) = 0: converged when |f_α| reaches round-off of the terms it sums, or
    // when it stops decreasing at a level far below them
    let mut prev = f64::INFINITY;
    let mut converged = false;
    let mut last = f64::INFINITY;
    for _ in 0..30 {
        let s = integrate(geo, u, alpha, mat, true, false, false, true);
        let fa = s.fa.amax();
        let scale = s.fa_scale.max(f64::MIN_POSITIVE);
        last = fa / scale;
        if fa == 0.0 || last <= 1e-14 || (fa >= 0.5 * prev && last < 1e-10) {
            converged = true;
            break;
        }
        if !fa.is_finite() {
            return Prepared::Done(Err(ElementError::LocalNoConvergence(fa)));
        }
        prev = fa;
        match s.kaa.lu().solve(&s.fa) {
            Some(da) => *alpha -= da,
            None => return Prepared::Done(Err(ElementError::SingularEnhanced)),
        }
    }
    if !converged {
        return Prepared::Done(Err(ElementError::LocalNoConvergence(last)));
    }
    Prepared::Condense
}

/// Copies the upper triangle of `k` into the lower one.
#[inline]
fn mirror_upper(k: &mut ElemMat) {
    for j in 0..24 {
        for i in 0..j {
            k[(j, i)] = k[(i, j)];
        }
    }
}

/// One full pass at (u, α): the condensed force (and tangent), and the linearisation for the next update.
/// St. Venant–Kirchhoff: the element-batched kernel with one lane ([`batch`]); other materials: the
/// general `Bᵀ ℂ B` path.
pub(crate) fn condensed(
    geo: &ElementGeometry,
    u: &[[f64; 3]; 8],
    alpha: &Enhanced,
    lin: &mut EnhancedLinearisation,
    mat: &dyn Material,
    want_tangent: bool,
    out: &mut ElementOutput,
) -> Result<(), ElementError> {
    if let Some(lame) = mat.lame() {
        return batch::condensed_one(Lane { geo, u: *u, alpha: *alpha }, lame, want_tangent, lin, out);
    }
    let s = integrate(&geo.0, u, alpha, mat, true, true, want_tangent, true);
    if !s.fa.iter().all(|x| x.is_finite()) {
        return Err(ElementError::LocalNoConvergence(f64::INFINITY));
    }
    let kaa_inv = s.kaa.try_inverse().ok_or(ElementError::SingularEnhanced)?;
    // (K_dα K_αα⁻¹)ᵀ = K_αα⁻¹ K_αd (K_αα symmetric), stored column-major: its column i is row i of
    // K_dα K_αα⁻¹, contiguous for the dot products below
    let tt = (s.kda * kaa_inv).transpose();
    out.f = s.fd - tt.tr_mul(&s.fa);
    if want_tangent {
        // K = K_dd − (K_dα K_αα⁻¹) K_αd on the upper triangle, mirrored: exactly symmetric
        let kad = s.kda.transpose();
        for j in 0..24 {
            let col = kad.column(j);
            for i in 0..=j {
                out.k[(i, j)] = s.kdd[(i, j)] - tt.column(i).dot(&col);
            }
        }
        mirror_upper(&mut out.k);
    }
    out.energy = s.energy;
    out.enhanced_residual = s.fa.norm_squared();
    lin.valid = true;
    lin.u = *u;
    lin.fa = s.fa;
    lin.kaa_inv = kaa_inv;
    lin.kaa_inv_kad = tt;
    Ok(())
}

/// A force-only pass at (u, α) that keeps the stored blocks `K_αα⁻¹`, `K_αα⁻¹ K_αd` of the last full
/// evaluation: the condensed force `f = f_d − (K_αα⁻¹ K_αd)ᵀ f_α` with those blocks, i.e. the residual of
/// modified Newton on the coupled `(u, α)` equations with the Jacobian of the last tangent evaluation —
/// the one whose factorization the global iteration is reusing. The point and `f_α` are stored for the
/// next one-step update. About a fifth of the cost of `condensed`: no `K_dα`, `K_αα` or inverse.
fn force_only(
    geo: &[GpGeom; 8],
    u: &[[f64; 3]; 8],
    alpha: &Enhanced,
    lin: &mut EnhancedLinearisation,
    mat: &dyn Material,
    out: &mut ElementOutput,
) -> Result<(), ElementError> {
    let s = integrate(geo, u, alpha, mat, true, true, false, false);
    if !s.fa.iter().all(|x| x.is_finite()) {
        lin.valid = false;
        return Err(ElementError::LocalNoConvergence(f64::INFINITY));
    }
    out.f = s.fd - lin.kaa_inv_kad.tr_mul(&s.fa);
    out.energy = s.energy;
    out.enhanced_residual = s.fa.norm_squared();
    lin.u = *u;
    lin.fa = s.fa;
    Ok(())
}

/// Consistent mass of one element as the 8 × 8 scalar matrix `∫ ρ N_a N_b dV` (the 24 × 24 mass is this
/// times the 3 × 3 identity). A 3×3×3 Gauss rule integrates it exactly for any trilinear geometry.
pub fn mass(x0: &[[f64; 3]; 8], density: f64) -> Result<SMatrix<f64, 8, 8>, ElementError> {
    const P: [f64; 3] = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
    const W: [f64; 3] = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
    let mut m = SMatrix::<f64, 8, 8>::zeros();
    let mut gp = 0;
    for (i, &xi) in P.iter().enumerate() {
        for (j, &eta) in P.iter().enumerate() {
            for (k, &zeta) in P.iter().enumerate() {
                let (n, dn) = shape([xi, eta, zeta]);
                let det = jacobian(x0, &dn).determinant();
                if !(det > 0.0) {
                    return Err(ElementError::NonPositiveJacobian { gauss_point: gp, det });
                }
                let w = W[i] * W[j] * W[k] * det * density;
                for a in 0..8 {
                    for b in 0..8 {
                        m[(a, b)] += w * n[a] * n[b];
                    }
                }
                gp += 1;
            }
        }
    }
    Ok(m)
}

/// Reference volume of the element (exact for trilinear geometry with the 2-point rule).
pub fn volume(x0: &[[f64; 3]; 8]) -> Result<f64, ElementError> {
    Ok(geometry(x0)?.iter().map(|g| g.dv).sum())
}

/// Minimum Jacobian determinant over the centroid and the Gauss points, the points where the element is
/// evaluated (a validity check for import). Corner determinants are not used: strongly but legitimately
/// distorted elements, such as those of the MacNeal–Harder distorted patch, have a negative one.
pub fn min_jacobian(x0: &[[f64; 3]; 8]) -> f64 {
    let (_, dn) = shape([0.0; 3]);
    let mut m = jacobian(x0, &dn).determinant();
    for g in 0..8 {
        let (_, dn) = shape(gauss_point(g));
        m = m.min(jacobian(x0, &dn).determinant());
    }
    m
}

/// Cauchy stress (Voigt, Pa) at the element centroid, for output.
pub fn cauchy_stress_centroid(
    x0: &[[f64; 3]; 8],
    u: &[[f64; 3]; 8],
    alpha: &Enhanced,
    mat: &dyn Material,
    form: Formulation,
) -> Result<Voigt, ElementError> {
    cauchy_stress_at(x0, u, alpha, mat, form, [0.0; 3])
}

/// Cauchy stress (Voigt, Pa) at the reference point `xi` of the element, including the enhanced part of
/// the deformation gradient (for nodal output, `xi` = a corner of [`NODE_XI`]).
pub fn cauchy_stress_at(
    x0: &[[f64; 3]; 8],
    u: &[[f64; 3]; 8],
    alpha: &Enhanced,
    mat: &dyn Material,
    form: Formulation,
    xi: [f64; 3],
) -> Result<Voigt, ElementError> {
    let (_, dn0) = shape([0.0; 3]);
    let j0 = jacobian(x0, &dn0);
    let det0 = j0.determinant();
    let (_, dn) = shape(xi);
    let j = jacobian(x0, &dn);
    let det = j.determinant();
    if !(det > 0.0) || !(det0 > 0.0) {
        return Err(ElementError::NonPositiveJacobian { gauss_point: 8, det: det.min(det0) });
    }
    let jinv = j.try_inverse().ok_or(ElementError::NonPositiveJacobian { gauss_point: 8, det })?;
    let j0inv = j0.try_inverse().ok_or(ElementError::NonPositiveJacobian { gauss_point: 8, det: det0 })?;
    let mut h = Matrix3::zeros();
    for a in 0..8 {
        let g = jinv.transpose() * Vector3::new(dn[a][0], dn[a][1], dn[a][2]);
        h += Vector3::new(u[a][0], u[a][1], u[a][2]) * g.transpose();
    }
    if form == Formulation::Enhanced {
        for k in 0..3 {
            let gt = j0inv.row(k).transpose() * (det0 / det * xi[k]);
            h += Vector3::new(alpha[3 * k], alpha[3 * k + 1], alpha[3 * k + 2]) * gt.transpose();
        }
    }
    let (s, _) = mat.stress_tangent(&green_strain(&h));
    let f = h + Matrix3::identity();
    let sigma = f * voigt_to_mat(&s) * f.transpose() / f.determinant();
    Ok(Voigt::from_column_slice(&[
        sigma[(0, 0)],
        sigma[(1, 1)],
        sigma[(2, 2)],
        sigma[(0, 1)],
        sigma[(1, 2)],
        sigma[(2, 0)],
    ]))
}
