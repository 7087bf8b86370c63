//! `[dispersions]` of a scenario as written and checked (issue 23): one entry per parameter
//! pattern, each a distribution.
//!
//! ```toml
//! [dispersions]
//! max_redraws = 100          # per parameter and run, for draws that break a physical rule
//! [dispersions.parameters]
//! "plant.base.mass"   = { dist = "truncated_normal", sd = 0.01, sigmas = 3, relative = true }
//! "plant.*.com"       = { dist = "normal", sd = 0.002 }
//! "plant.base.inertia" = { dist = "physical_inertia",
//!                          moments = { dist = "normal", sd = 0.03 },
//!                          rotation = { dist = "normal", sd = 1.0, unit = "deg" } }
//! "initial.q.base_attitude" = { dist = "normal", sd = 0.5, unit = "deg" }
//! "controller.gain_period_ticks" = { dist = "choice", values = [10, 20] }
//! ```
//!
//! Distributions: `normal` (mean, default 0, and sd), `truncated_normal` (sd and either
//! `sigmas = k`, bounds relative to the spread, mean +- k sd, or `bounds = [lo, hi]`, absolute),
//! `uniform` (`bounds`), `choice` (`values`, equally likely), `fixed` (`value`). The first
//! three draw a deviation from the nominal: added (`relative = false`, the default) or a
//! fraction of it (`relative = true`: nominal (1 + d)); `choice` and `fixed` give the value.
//! `unit = "deg"` reads an angle parameter's numbers in degrees. What each name means is in
//! [`super::params`].

use serde::Deserialize;
use std::collections::BTreeMap;

/// Redraw budget per parameter and run when none is given.
pub const DEFAULT_MAX_REDRAWS: u32 = 100;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DispersionsFile {
    max_redraws: Option<u32>,
    #[serde(default)]
    parameters: BTreeMap<String, EntryFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntryFile {
    dist: String,
    mean: Option<f64>,
    sd: Option<f64>,
    sigmas: Option<f64>,
    bounds: Option<[f64; 2]>,
    values: Option<Vec<f64>>,
    value: Option<f64>,
    #[serde(default)]
    relative: bool,
    unit: Option<String>,
    moments: Option<Box<EntryFile>>,
    rotation: Option<Box<EntryFile>>,
}

/// A checked distribution, in the units written (degrees converted when a parameter is
/// resolved, [`super::params`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Dist {
    Normal {
        mean: f64,
        sd: f64,
    },
    TruncatedNormal {
        mean: f64,
        sd: f64,
        lo: f64,
        hi: f64,
    },
    Uniform {
        lo: f64,
        hi: f64,
    },
    Choice(Vec<f64>),
    Fixed(f64),
    /// Principal moments each scaled by (1 + d), d from `moments`, and the principal axes
    /// turned by an angle from `rotation` (rad) about a uniformly random axis.
    PhysicalInertia {
        moments: Box<Dist>,
        rotation: Box<Dist>,
    },
}

impl Dist {
    /// Whether the draw is a deviation from the nominal (normal, truncated, uniform).
    pub fn is_deviation(&self) -> bool {
        matches!(
            self,
            Dist::Normal { .. } | Dist::TruncatedNormal { .. } | Dist::Uniform { .. }
        )
    }

    /// Every number of the distribution multiplied by `k` (degrees to radians).
    pub fn scaled(&self, k: f64) -> Dist {
        match self {
            Dist::Normal { mean, sd } => Dist::Normal {
                mean: mean * k,
                sd: sd * k,
            },
            Dist::TruncatedNormal { mean, sd, lo, hi } => Dist::TruncatedNormal {
                mean: mean * k,
                sd: sd * k,
                lo: lo * k,
                hi: hi * k,
            },
            Dist::Uniform { lo, hi } => Dist::Uniform {
                lo: lo * k,
                hi: hi * k,
            },
            Dist::Choice(v) => Dist::Choice(v.iter().map(|x| x * k).collect()),
            Dist::Fixed(v) => Dist::Fixed(v * k),
            Dist::PhysicalInertia { .. } => self.clone(),
        }
    }
}

/// One checked entry: the pattern as written and what it draws.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub pattern: String,
    pub dist: Dist,
    pub relative: bool,
    /// `unit = "deg"`.
    pub deg: bool,
}

/// `[dispersions]` checked.
#[derive(Clone, Debug, PartialEq)]
pub struct DispersionSpec {
    pub max_redraws: u32,
    /// In the order of their patterns (sorted).
    pub entries: Vec<Entry>,
}

/// `[dispersions]` checked: every entry's fields, each error naming
/// `dispersions.parameters."PATTERN".FIELD` and the value.
pub fn check(f: &DispersionsFile) -> Result<DispersionSpec, String> {
    let max_redraws = f.max_redraws.unwrap_or(DEFAULT_MAX_REDRAWS);
    if max_redraws > 100_000 {
        return Err(format!(
            "dispersions.max_redraws = {max_redraws}: must be at most 100000"
        ));
    }
    let mut entries = Vec::new();
    for (pattern, e) in &f.parameters {
        let field = format!("dispersions.parameters.\"{pattern}\"");
        let (dist, deg) = dist(e, &field)?;
        if e.relative && !dist.is_deviation() {
            return Err(format!(
                "{field}.relative = true: dist = \"{}\" gives the value itself (relative needs normal, truncated_normal or uniform)",
                e.dist
            ));
        }
        entries.push(Entry {
            pattern: pattern.clone(),
            dist,
            relative: e.relative,
            deg,
        });
    }
    Ok(DispersionSpec {
        max_redraws,
        entries,
    })
}

fn finite(field: &str, name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{field}.{name} = {v}: must be a finite number"))
    }
}

fn need<T: Copy>(field: &str, name: &str, dist: &str, v: Option<T>) -> Result<T, String> {
    v.ok_or_else(|| format!("{field}.{name}: missing (dist = \"{dist}\" needs it)"))
}

/// The fields an entry may not have for its distribution, named in the error.
fn refuse_extra(field: &str, e: &EntryFile, allowed: &[&str]) -> Result<(), String> {
    let present = [
        ("mean", e.mean.is_some()),
        ("sd", e.sd.is_some()),
        ("sigmas", e.sigmas.is_some()),
        ("bounds", e.bounds.is_some()),
        ("values", e.values.is_some()),
        ("value", e.value.is_some()),
        ("moments", e.moments.is_some()),
        ("rotation", e.rotation.is_some()),
    ];
    match present.iter().find(|(n, p)| *p && !allowed.contains(n)) {
        Some((n, _)) => Err(format!("{field}.{n}: not a field of dist = \"{}\"", e.dist)),
        None => Ok(()),
    }
}

fn sd(field: &str, e: &EntryFile) -> Result<f64, String> {
    let sd = finite(field, "sd", need(field, "sd", &e.dist, e.sd)?)?;
    if sd > 0.0 {
        Ok(sd)
    } else {
        Err(format!("{field}.sd = {sd}: must be > 0"))
    }
}

fn bounds(field: &str, e: &EntryFile) -> Result<(f64, f64), String> {
    let [lo, hi] = need(field, "bounds", &e.dist, e.bounds)?;
    finite(field, "bounds[0]", lo)?;
    finite(field, "bounds[1]", hi)?;
    if lo < hi {
        Ok((lo, hi))
    } else {
        Err(format!(
            "{field}.bounds = [{lo}, {hi}]: the first must be below the second"
        ))
    }
}

/// The distribution of an entry (and whether its numbers are degrees).
fn dist(e: &EntryFile, field: &str) -> Result<(Dist, bool), String> {
    let deg = match e.unit.as_deref() {
        None | Some("rad") | Some("si") => false,
        Some("deg") => true,
        Some(u) => {
            return Err(format!(
                "{field}.unit = \"{u}\": must be \"deg\" or \"rad\" (other quantities are SI)"
            ))
        }
    };
    let d = match e.dist.as_str() {
        "normal" => {
            refuse_extra(field, e, &["mean", "sd"])?;
            let mean = finite(field, "mean", e.mean.unwrap_or(0.0))?;
            Dist::Normal {
                mean,
                sd: sd(field, e)?,
            }
        }
        "truncated_normal" => {
            refuse_extra(field, e, &["mean", "sd", "sigmas", "bounds"])?;
            let mean = finite(field, "mean", e.mean.unwrap_or(0.0))?;
            let sd = sd(field, e)?;
            let (lo, hi) = match (e.sigmas, e.bounds) {
                (Some(k), None) if k.is_finite() && k >= 0.5 => (mean - k * sd, mean + k * sd),
                (Some(k), None) => {
                    return Err(format!(
                        "{field}.sigmas = {k}: must be at least 0.5 (bounds at mean +- k sd)"
                    ))
                }
                (None, Some(_)) => bounds(field, e)?,
                (Some(_), Some(_)) => {
                    return Err(format!("{field}: give sigmas or bounds, not both"))
                }
                (None, None) => {
                    return Err(format!(
                        "{field}: dist = \"truncated_normal\" needs sigmas (relative bounds) or bounds (absolute)"
                    ))
                }
            };
            // Rejection sampling: refuse a window the normal rarely reaches.
            let mass = normal_mass(mean, sd, lo, hi);
            if mass < 0.01 {
                return Err(format!(
                    "{field}.bounds = [{lo}, {hi}]: holds {mass:.1e} of the normal's probability (at least 0.01 needed)"
                ));
            }
            Dist::TruncatedNormal { mean, sd, lo, hi }
        }
        "uniform" => {
            refuse_extra(field, e, &["bounds"])?;
            let (lo, hi) = bounds(field, e)?;
            Dist::Uniform { lo, hi }
        }
        "choice" => {
            refuse_extra(field, e, &["values"])?;
            let v = e.values.clone().unwrap_or_default();
            if v.is_empty() {
                return Err(format!("{field}.values: missing or empty (dist = \"choice\")"));
            }
            for (i, x) in v.iter().enumerate() {
                finite(field, &format!("values[{i}]"), *x)?;
            }
            Dist::Choice(v)
        }
        "fixed" => {
            refuse_extra(field, e, &["value"])?;
            Dist::Fixed(finite(field, "value", need(field, "value", &e.dist, e.value)?)?)
        }
        "physical_inertia" => {
            refuse_extra(field, e, &["moments", "rotation"])?;
            let sub = |name: &str, v: &Option<Box<EntryFile>>| -> Result<Dist, String> {
                let f = format!("{field}.{name}");
                let e = v.as_ref().ok_or_else(|| {
                    format!("{f}: missing (dist = \"physical_inertia\" needs moments and rotation)")
                })?;
                let (d, deg) = dist(e, &f)?;
                if !d.is_deviation() {
                    return Err(format!(
                        "{f}.dist = \"{}\": must be normal, truncated_normal or uniform",
                        e.dist
                    ));
                }
                Ok(if deg { d.scaled(1f64.to_radians()) } else { d })
            };
            Dist::PhysicalInertia {
                moments: Box::new(sub("moments", &e.moments)?),
                rotation: Box::new(sub("rotation", &e.rotation)?),
            }
        }
        other => {
            return Err(format!(
                "{field}.dist = \"{other}\": must be normal, truncated_normal, uniform, choice, fixed or physical_inertia"
            ))
        }
    };
    Ok((d, deg))
}

/// P(lo <= X <= hi) for X ~ N(mean, sd).
fn normal_mass(mean: f64, sd: f64, lo: f64, hi: f64) -> f64 {
    let cdf = |x: f64| 0.5 * libm::erfc(-(x - mean) / (sd * std::f64::consts::SQRT_2));
    cdf(hi) - cdf(lo)
}
