//! `flight-pil-host table REPORT.json...`: the rates table of issue 24 (which flight processor
//! is enough for the law at 1 kHz) from the runs' reports, as markdown.

use serde_json::Value;

fn get<'a>(v: &'a Value, path: &[&str]) -> &'a Value {
    path.iter().fold(v, |v, k| &v[*k])
}

fn num(v: &Value, path: &[&str]) -> String {
    match get(v, path).as_f64() {
        Some(x) if x.abs() >= 1e5 => format!("{:.2} M", x / 1e6),
        Some(x) if x.fract() == 0.0 => format!("{x:.0}"),
        Some(x) => format!("{x:.1}"),
        None => "-".into(),
    }
}

/// The image's-schedule reference: its final error and the difference, or "bit-identical".
fn schedule(f: &Value) -> String {
    match (
        f["schedule_reference"].as_f64(),
        f["schedule_bit_identical"].as_bool(),
    ) {
        (Some(r), Some(true)) => format!("{r:.4}, bit-identical"),
        (Some(r), _) => format!(
            "{r:.4}, {:.2} %",
            100.0 * f["schedule_difference"].as_f64().unwrap_or(f64::NAN)
        ),
        _ => "-".into(),
    }
}

pub fn table(paths: &[String]) -> Result<bool, String> {
    let mut rows = Vec::new();
    for p in paths {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{p}: {e}"))?;
        let v: Value = serde_json::from_str(&text).map_err(|e| format!("{p}: {e}"))?;
        rows.push(v);
    }
    println!("| target | MIPS | states | late | misses | command p50 / p99.9 / max (instr.) | solve p50 (instr.) | solve p50 (ticks) | gain age p50 / p99 / max (ticks) | fresh / held / fallback / safe | final error | in-process, image's schedule | one P, L (P, L) |");
    println!("|---|---:|---:|---:|---:|---|---:|---:|---|---|---:|---|---|");
    for v in &rows {
        let s = &v["summary"];
        let c = |k: &str| num(s, &["command_instructions", k]);
        let a = |k: &str| num(s, &["gain", "age_ticks", k]);
        let g = |k: &str| num(s, &["gain", k]);
        let f = &v["final_error"];
        println!(
            "| {} | {} | {} | {} | {} | {} / {} / {} | {} | {} | {} / {} / {} | {} / {} / {} / {} | {:.4} | {} | {:.4}, {:.1} % ({}, {}) |",
            v["target"].as_str().unwrap_or("?"),
            num(v, &["modelled_mips"]),
            num(s, &["deadlines", "states"]),
            num(s, &["deadlines", "late"]),
            num(s, &["deadlines", "misses_not_injected"]),
            c("p50"),
            c("p999"),
            c("max"),
            num(s, &["gain", "instructions", "p50"]),
            num(s, &["gain", "duration_ticks", "p50"]),
            a("p50"),
            a("p99"),
            a("max"),
            g("fresh_commands"),
            g("held_commands"),
            g("fallback_commands"),
            g("safe_commands"),
            f["image"].as_f64().unwrap_or(f64::NAN),
            schedule(f),
            f["reference"].as_f64().unwrap_or(f64::NAN),
            100.0 * f["relative_difference"].as_f64().unwrap_or(f64::NAN),
            f["reference_period_ticks"],
            f["reference_latency_ticks"],
        );
    }
    Ok(true)
}
