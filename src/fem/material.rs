//! Constitutive laws for the total-Lagrangian solid.
//!
//! A material maps the Green–Lagrange strain `E = (FᵀF − I)/2` to the second Piola–Kirchhoff stress `S`
//! and the material tangent `ℂ = ∂S/∂E`. Everything is in Voigt notation with the order
//! `[11, 22, 33, 12, 23, 31]` and *engineering* shear strains (`2E₁₂`, ...), so `S·E` is the energy density
//! rate and the tangent is symmetric.
//!
//! St. Venant–Kirchhoff, `S = λ tr(E) I + 2μ E`, is the law the wing needs: its strains stay around 1e-3
//! while rotations are large, which is exactly the regime where this law is an accurate and cheap
//! extension of linear elasticity. It is not suitable for large compressive strains.

use nalgebra::{SMatrix, SVector};
use thiserror::Error;

/// Voigt vector of six strain or stress components.
pub type Voigt = SVector<f64, 6>;
/// Voigt 6×6 material tangent.
pub type Tangent = SMatrix<f64, 6, 6>;

/// A hyperelastic material: stress and tangent from the Green–Lagrange strain, plus density for mass.
pub trait Material: Sync + Send {
    /// Second Piola–Kirchhoff stress and its tangent `∂S/∂E` at Green–Lagrange strain `e` (Voigt, engineering
    /// shears).
    fn stress_tangent(&self, e: &Voigt) -> (Voigt, Tangent);
    /// Strain-energy density per unit reference volume (used by line search and tests).
    fn energy(&self, e: &Voigt) -> f64;
    /// Reference mass density (kg/m³).
    fn density(&self) -> f64;
    /// The Lamé constants `(λ, μ)` (Pa) when the law is St. Venant–Kirchhoff (`ℂ` isotropic and
    /// constant): the element then forms `Bᵀ ℂ B` in closed form instead of through the 6 × 6 product.
    fn lame(&self) -> Option<(f64, f64)> {
        None
    }
}

/// Invalid material parameter (value named).
#[derive(Debug, Error, PartialEq)]
pub enum MaterialError {
    /// Young's modulus must be positive and finite.
    #[error("Young's modulus must be positive and finite, got {0} Pa")]
    YoungsModulus(f64),
    /// Poisson's ratio must lie in (-1, 0.5).
    #[error("Poisson's ratio must lie in (-1, 0.5), got {0}")]
    PoissonRatio(f64),
    /// Density must be positive and finite.
    #[error("density must be positive and finite, got {0} kg/m^3")]
    Density(f64),
}

/// St. Venant–Kirchhoff material: linear isotropic elasticity between `S` and `E`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StVenantKirchhoff {
    /// Young's modulus (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio (-).
    pub poisson_ratio: f64,
    /// Density (kg/m³).
    pub density: f64,
    c: Tangent,
}

impl StVenantKirchhoff {
    /// Validated constructor.
    pub fn new(youngs_modulus: f64, poisson_ratio: f64, density: f64) -> Result<Self, MaterialError> {
        if !(youngs_modulus.is_finite() && youngs_modulus > 0.0) {
            return Err(MaterialError::YoungsModulus(youngs_modulus));
        }
        if !(poisson_ratio.is_finite() && poisson_ratio > -1.0 && poisson_ratio < 0.5) {
            return Err(MaterialError::PoissonRatio(poisson_ratio));
        }
        if !(density.is_finite() && density > 0.0) {
            return Err(MaterialError::Density(density));
        }
        let (e, nu) = (youngs_modulus, poisson_ratio);
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let mu = e / (2.0 * (1.0 + nu));
        let mut c = Tangent::zeros();
        for i in 0..3 {
            for j in 0..3 {
                c[(i, j)] = lambda;
            }
            c[(i, i)] += 2.0 * mu;
            c[(i + 3, i + 3)] = mu;
        }
        Ok(Self { youngs_modulus, poisson_ratio, density, c })
    }
}

impl Material for StVenantKirchhoff {
    fn stress_tangent(&self, e: &Voigt) -> (Voigt, Tangent) {
        (self.c * e, self.c)
    }
    fn energy(&self, e: &Voigt) -> f64 {
        0.5 * e.dot(&(self.c * e))
    }
    fn density(&self) -> f64 {
        self.density
    }
    fn lame(&self) -> Option<(f64, f64)> {
        let (e, nu) = (self.youngs_modulus, self.poisson_ratio);
        Some((e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), e / (2.0 * (1.0 + nu))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn svk_uniaxial_stress_gives_youngs_modulus() {
        let m = StVenantKirchhoff::new(2.0e9, 0.3, 1000.0).unwrap();
        // uniaxial stress: E11 = s/E, E22 = E33 = -nu s/E
        let s = 1.0e6;
        let e = Voigt::from_column_slice(&[s / 2.0e9, -0.3 * s / 2.0e9, -0.3 * s / 2.0e9, 0.0, 0.0, 0.0]);
        let (st, _) = m.stress_tangent(&e);
        assert!((st[0] - s).abs() < 1e-9 * s);
        assert!(st[1].abs() < 1e-9 * s && st[2].abs() < 1e-9 * s);
    }
    #[test]
    fn svk_rejects_bad_parameters() {
        assert_eq!(StVenantKirchhoff::new(-1.0, 0.3, 1.0), Err(MaterialError::YoungsModulus(-1.0)));
        assert_eq!(StVenantKirchhoff::new(1.0, 0.5, 1.0), Err(MaterialError::PoissonRatio(0.5)));
        assert_eq!(StVenantKirchhoff::new(1.0, 0.3, 0.0), Err(MaterialError::Density(0.0)));
    }
}
