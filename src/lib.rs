//! flapfsi: flapping-wing fluid–structure interaction.
pub mod fem;
