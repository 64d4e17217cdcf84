//! Structural finite elements: meshes, the enhanced-strain brick, assembly, sparse solvers, modal analysis
//! and nonlinear statics (total Lagrangian, SI units, frames as in CONTRACT.md).

pub mod assembly;
pub mod hex8;
pub mod linsolve;
pub mod material;
pub mod mesh;
pub mod modal;
pub mod statics;
pub mod import;
pub mod vtk;
