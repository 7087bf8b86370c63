//! `[controller.compensation]`: the gain-freshness compensations of issue 25
//! (`controller::control::compensation`) for the two-rate law, each off unless named:
//!
//! ```toml
//! [controller.compensation]
//! solve_time = "expected_use"    # or "snapshot" (default): K(t) at the expected use
//! state = "sdc_model"            # or "snapshot" (default): the state predicted to then
//! interpolation = "extrapolate"  # or "hold" (default): X extrapolated to each tick
//! [controller.compensation.latency]  # the online latency estimate (defaults shown)
//! percentile = 0.9
//! window = 16                    # observations, 1..=32
//! initial_s = 0.0                # before the first observation
//! max_s = 0.1                    # the largest lead, s (<= 1)
//! ```

use controller::control::compensation::{
    Compensation, CompensationError, GainInterpolation, LatencyOptions, SolveTime, StatePrediction,
    MAX_LATENCY_WINDOW, MAX_LEAD_S,
};
use serde::Deserialize;

const FIELD: &str = "controller.compensation";

/// The table as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CompensationFile {
    solve_time: Option<String>,
    state: Option<String>,
    interpolation: Option<String>,
    #[serde(default)]
    latency: LatencyFile,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct LatencyFile {
    percentile: Option<f64>,
    window: Option<toml::Value>,
    initial_s: Option<f64>,
    max_s: Option<f64>,
}

/// The names of the choices, as scenario files and the Python bindings write them.
pub const SOLVE_TIMES: [(&str, SolveTime); 2] = [
    ("snapshot", SolveTime::Snapshot),
    ("expected_use", SolveTime::ExpectedUse),
];
pub const STATES: [(&str, StatePrediction); 2] = [
    ("snapshot", StatePrediction::Snapshot),
    ("sdc_model", StatePrediction::SdcModel),
];
pub const INTERPOLATIONS: [(&str, GainInterpolation); 2] = [
    ("hold", GainInterpolation::Hold),
    ("extrapolate", GainInterpolation::Extrapolate),
];

/// The choice named `v` among `choices`, or an error naming `field` and the value.
pub fn pick<T: Copy>(field: &str, v: &str, choices: &[(&str, T)]) -> Result<T, String> {
    if let Some((_, c)) = choices.iter().find(|(name, _)| *name == v) {
        return Ok(*c);
    }
    let names: Vec<String> = choices.iter().map(|(n, _)| format!("\"{n}\"")).collect();
    Err(format!("{field} = \"{v}\": must be {}", names.join(" or ")))
}

/// The file's choice for `[controller.compensation] field`, off (the default) when absent.
fn choice<T: Copy + Default>(
    field: &str,
    v: &Option<String>,
    choices: &[(&str, T)],
) -> Result<T, String> {
    v.as_deref().map_or(Ok(T::default()), |v| {
        pick(&format!("{FIELD}.{field}"), v, choices)
    })
}

/// The checked compensation (every error names the field and its value).
pub(super) fn compensation(f: &CompensationFile) -> Result<Compensation, String> {
    let solve_time = choice("solve_time", &f.solve_time, &SOLVE_TIMES)?;
    let state = choice("state", &f.state, &STATES)?;
    let interpolation = choice("interpolation", &f.interpolation, &INTERPOLATIONS)?;
    let d = LatencyOptions::DEFAULT;
    let l = &f.latency;
    let window = match &l.window {
        None => d.window,
        Some(toml::Value::Integer(i)) => usize::try_from(*i).unwrap_or(0),
        Some(v) => {
            return Err(format!(
                "{FIELD}.latency.window = {v}: must be a whole number of observations (an integer)"
            ))
        }
    };
    let c = Compensation {
        solve_time,
        state,
        interpolation,
        latency: LatencyOptions {
            percentile: l.percentile.unwrap_or(d.percentile),
            window,
            initial_s: l.initial_s.unwrap_or(d.initial_s),
            max_s: l.max_s.unwrap_or(d.max_s),
        },
    };
    c.check().map_err(|e| match e {
        CompensationError::Percentile { value } => {
            format!("{FIELD}.latency.percentile = {value}: must be in (0, 1]")
        }
        CompensationError::Window { .. } => format!(
            "{FIELD}.latency.window = {}: must be 1 to {MAX_LATENCY_WINDOW}",
            l.window
                .as_ref()
                .map_or(window.to_string(), |v| v.to_string())
        ),
        CompensationError::InitialLatency { value } => format!(
            "{FIELD}.latency.initial_s = {value}: must be >= 0 and <= latency.max_s ({})",
            c.latency.max_s
        ),
        CompensationError::MaxLatency { value } => {
            format!("{FIELD}.latency.max_s = {value}: must be > 0 and at most {MAX_LEAD_S} s")
        }
    })?;
    Ok(c)
}
