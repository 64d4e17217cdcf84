//! Post-processing shared by every model: Fourier analysis of W_tip, output files, plots.

pub mod fourier;
pub mod output;
pub mod plots;
pub mod tip;
