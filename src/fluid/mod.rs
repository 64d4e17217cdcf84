//! The fluid models: an unsteady vortex-lattice method with edge separation ([`uvlm`]) and a
//! quasi-steady panel model (drag law + 3-D potential-flow added mass, [`quasi_steady`]).
//!
//! - [`lattice`]: vortex rings on a (deforming) mid-surface grid;
//! - [`biot_savart`]: the regularised segment kernel (Vatistas n = 2 core);
//! - [`kernel`]: structure-of-arrays segment sets and the vectorised direct sum (bitwise the scalar one);
//! - [`tree`]: tree-code sums (quadrupole boxes, grouped targets) over many segments, direct sum as θ = 0;
//! - [`uvlm`]: no-penetration solve, wake shedding and free-wake convection;
//! - [`particles`]: the far wake as amalgamated vortex particles;
//! - [`loads`]: Kutta–Joukowski + dΓ/dt loads per panel, totals, moment;
//! - [`quasi_steady`]: the paper's drag law per panel and the added-mass operator.
//!
//! A coupling layer drives the UVLM like this (body frame = the root's rotating frame):
//! ```no_run
//! use flapfsi::fluid::{lattice::Lattice, uvlm::{Pose, StepInput, Uvlm, UvlmConfig}};
//! use nalgebra::Vector3;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let (ns, nc) = (16, 8);
//! let grid: Vec<Vector3<f64>> = (0..=ns).flat_map(|j| (0..=nc).map(move |i|
//!     Vector3::new(-0.01 + 0.02 * i as f64 / nc as f64, 0.05 * j as f64 / ns as f64, 0.0))).collect();
//! let lattice = Lattice::from_grid(grid.clone(), ns, nc, 0.25)?;       // mid-surface points, body frame
//! let mut uvlm = Uvlm::new(lattice, UvlmConfig::all_free_edges(1.25, 1e-3))?;
//! uvlm.set_shape(grid)?;                                             // deformed shape: refactorises
//! let v = vec![Vector3::zeros(); uvlm.lattice.grid.len()];           // inertial grid-point velocities
//! let loads = uvlm.step(&StepInput { t: 1e-3, pose: Pose::flap(0.01, Vector3::zeros()),
//!                                    grid_velocity: &v, moment_point: Vector3::zeros() })?;
//! let _per_panel = (&loads.panel_force, &loads.panel_point, &loads.pressure);
//! # Ok(()) }
//! ```

pub mod biot_savart;
pub mod kernel;
pub mod lattice;
pub mod loads;
pub mod particles;
pub mod quasi_steady;
pub mod tree;
pub mod uvlm;
