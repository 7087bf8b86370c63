//! Dispersions of a campaign (issue 23): the `[dispersions]` section of a scenario ([`spec`]),
//! what each parameter name means and how its value enters a run and is read back
//! ([`params`]), the physical dispersion of an inertia ([`inertia`]) and the random streams,
//! one per run seed and parameter name ([`rng`]).

pub mod inertia;
pub mod params;
pub mod rng;
pub mod spec;
