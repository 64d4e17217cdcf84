//! The fluid models: an unsteady vortex-lattice method with edge separation ([`uvlm`]) and a
//! quasi-steady panel model (drag law + 3-D potential-flow added mass, [`quasi_steady`]).
//!
//! - [`lattice`]: vortex rings on a (deforming) mid-surface grid;
//! - [`biot_savart`]: the regularised segment kernel (Vatistas n = 2 core);
//! - [`tree`]: Barnes–Hut sums over many segments (wake), direct sum as θ = 0;
//! - [`uvlm`]: no-penetration solve, wake shedding and free-wake convection;
//! - [`loads`]: Kutta–Joukowski + dΓ/dt loads per panel, totals, moment;
//! - [`quasi_steady`]: the paper's drag law per panel and the added-mass operator.

pub mod biot_savart;
pub mod lattice;
pub mod loads;
pub mod quasi_steady;
pub mod tree;
pub mod uvlm;
