//! flapfsi: flapping-wing fluid–structure interaction.
