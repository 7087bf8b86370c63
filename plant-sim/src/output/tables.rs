//! The final-error tables a person reads: a run's (or two runs') final errors beside the
//! paper's published ones, as terminal text and markdown, and the one-line health report. The
//! tables print base position in m and every revolute coordinate in deg, as the paper's Tables
//! B.4 to B.6 do.

use super::joints::{groups, Joints};
use super::paper_tables::PaperTable;
use super::summary::Summary;
use std::fmt::Write as _;

/// One column of a final-error table.
#[derive(Clone, Debug)]
pub struct Column {
    pub header: String,
    /// SI values, one per joint (NaN: not available).
    pub values: Vec<f64>,
}

impl Column {
    pub fn paper(t: &PaperTable, n: usize) -> Column {
        Column {
            header: format!("paper {}", t.id),
            values: (0..n)
                .map(|i| if i < 20 { t.si(i) } else { f64::NAN })
                .collect(),
        }
    }
}

/// A final-error table: joints down, runs (and published tables) across.
#[derive(Clone, Debug)]
pub struct ErrorTable {
    pub title: String,
    pub joints: Joints,
    pub columns: Vec<Column>,
    /// Lines printed under the table.
    pub notes: Vec<String>,
}

fn cell(v: f64) -> String {
    if v.is_nan() {
        "-".to_string()
    } else {
        format!("{v:+.4}")
    }
}

impl ErrorTable {
    /// Rows of cells: joint, unit, one per column; group rows carry the group maxima.
    fn rows(&self) -> (Vec<Vec<String>>, Vec<Vec<String>>) {
        let j = &self.joints;
        let mut joint_rows = Vec::new();
        for i in 0..j.len() {
            let mut row = vec![j.names[i].clone(), j.shown_unit(i).to_string()];
            row.extend(self.columns.iter().map(|c| cell(j.shown(i, c.values[i]))));
            joint_rows.push(row);
        }
        let mut group_rows = Vec::new();
        for g in groups(j) {
            let unit = j.shown_unit(g.indices[0]);
            let mut row = vec![format!("max |error| {}", g.title), unit.to_string()];
            for c in &self.columns {
                let m = g
                    .indices
                    .iter()
                    .map(|&i| j.shown(i, c.values[i]).abs())
                    .fold(f64::NAN, f64::max);
                row.push(if m.is_nan() {
                    "-".into()
                } else {
                    format!("{m:.4}")
                });
            }
            group_rows.push(row);
        }
        (joint_rows, group_rows)
    }

    fn headers(&self) -> Vec<String> {
        let mut h = vec!["joint".to_string(), "unit".to_string()];
        h.extend(self.columns.iter().map(|c| c.header.clone()));
        h
    }

    /// Plain text for the terminal.
    pub fn text(&self) -> String {
        let headers = self.headers();
        let (rows, group_rows) = self.rows();
        let mut width: Vec<usize> = headers.iter().map(|h| h.len()).collect();
        for r in rows.iter().chain(&group_rows) {
            for (w, c) in width.iter_mut().zip(r) {
                *w = (*w).max(c.len());
            }
        }
        let line = |cells: &[String]| -> String {
            let mut s = String::new();
            for (k, (c, w)) in cells.iter().zip(&width).enumerate() {
                if k < 2 {
                    let _ = write!(s, "{c:<w$}  ");
                } else {
                    let _ = write!(s, "{c:>w$}  ");
                }
            }
            s.trim_end().to_string() + "\n"
        };
        let rule =
            "-".repeat(width.iter().sum::<usize>() + 2 * width.len().saturating_sub(1)) + "\n";
        let mut out = format!("{}\n", self.title);
        out += &line(&headers);
        out += &rule;
        let gs = groups(&self.joints);
        for g in &gs {
            for &i in &g.indices {
                out += &line(&rows[i]);
            }
        }
        out += &rule;
        for r in &group_rows {
            out += &line(r);
        }
        for n in &self.notes {
            out += n;
            out.push('\n');
        }
        out
    }

    /// GitHub markdown.
    pub fn markdown(&self) -> String {
        let headers = self.headers();
        let (rows, group_rows) = self.rows();
        let row = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        let mut out = row(&headers);
        let mut align = vec!["---".to_string(), "---".to_string()];
        align.extend(self.columns.iter().map(|_| "---:".to_string()));
        out += &row(&align);
        for g in groups(&self.joints) {
            for &i in &g.indices {
                out += &row(&rows[i]);
            }
        }
        for r in &group_rows {
            let mut r = r.clone();
            r[0] = format!("**{}**", r[0].replace('|', "\\|"));
            out += &row(&r);
        }
        out
    }

    /// An HTML `<table>` (for `sms-sim view`'s pages): the joints by group, then the group
    /// maxima in bold, then the notes; every cell escaped.
    pub fn html(&self) -> String {
        use super::page::escape_html as esc;
        let (rows, group_rows) = self.rows();
        let row = |cells: &[String], tag: &str, class: &str| {
            let mut s = format!("<tr class=\"{class}\">");
            for (k, c) in cells.iter().enumerate() {
                let align = if k < 2 { "" } else { " class=\"num\"" };
                let _ = write!(s, "<{tag}{align}>{}</{tag}>", esc(c));
            }
            s + "</tr>\n"
        };
        let mut out = format!(
            "<table class=\"errors\"><caption>{}</caption>\n<thead>{}</thead><tbody>\n",
            esc(&self.title),
            row(&self.headers(), "th", "")
        );
        for g in groups(&self.joints) {
            for &i in &g.indices {
                out += &row(&rows[i], "td", g.key);
            }
        }
        for r in &group_rows {
            out += &row(r, "td", "group-max");
        }
        out += "</tbody></table>\n";
        for n in &self.notes {
            let _ = writeln!(out, "<p class=\"note\">{}</p>", esc(n));
        }
        out
    }
}

/// The final-error table of one run, beside the paper's table when the scenario names one.
pub fn run_table(summary: &Summary) -> ErrorTable {
    let joints = summary.joints();
    let n = joints.len();
    let mut columns = vec![Column {
        header: "this run".into(),
        values: summary.final_errors(),
    }];
    let mut notes = Vec::new();
    if let Some(id) = &summary.paper_table {
        match super::paper_tables::table(id) {
            Some(t) if joints.is_paper_robot() => {
                columns.push(Column::paper(t, n));
                notes.push(format!("paper Table {}: {}", t.id, t.title));
            }
            Some(t) => notes.push(format!(
                "paper Table {} not shown: this model's coordinates are not the paper's",
                t.id
            )),
            None => notes.push(format!("paper table '{id}' is not one of B.4, B.5, B.6")),
        }
    }
    ErrorTable {
        title: table_title(summary),
        joints,
        columns,
        notes,
    }
}

fn table_title(s: &Summary) -> String {
    let state = if s.completed {
        String::new()
    } else {
        " (run stopped early)".to_string()
    };
    format!(
        "Final error q(t) - q_ref at t = {:.3} s{state}: {}",
        s.t_end, s.scenario
    )
}

/// The final errors of two runs side by side, each beside its paper table when it names one.
pub fn compare_table(a: (&str, &Summary), b: (&str, &Summary)) -> Result<ErrorTable, String> {
    let joints = a.1.joints();
    if b.1.joints != a.1.joints {
        return Err(format!(
            "the runs '{}' and '{}' have different joints",
            a.0, b.0
        ));
    }
    let n = joints.len();
    let mut columns = vec![
        Column {
            header: a.0.to_string(),
            values: a.1.final_errors(),
        },
        Column {
            header: b.0.to_string(),
            values: b.1.final_errors(),
        },
    ];
    let mut notes = vec![
        format!("{}: {}", a.0, a.1.scenario),
        format!("{}: {}", b.0, b.1.scenario),
    ];
    if joints.is_paper_robot() {
        let mut seen = Vec::new();
        for s in [a.1, b.1] {
            if let Some(t) = s
                .paper_table
                .as_deref()
                .and_then(super::paper_tables::table)
            {
                if !seen.contains(&t.id) {
                    seen.push(t.id);
                    columns.push(Column::paper(t, n));
                    notes.push(format!("paper Table {}: {}", t.id, t.title));
                }
            }
        }
    }
    let title = if a.1.t_end == b.1.t_end {
        format!("Final error q(t) - q_ref at t = {:.3} s", a.1.t_end)
    } else {
        format!(
            "Final error q(t) - q_ref at t = {:.3} s ({}) / {:.3} s ({})",
            a.1.t_end, a.0, b.1.t_end, b.0
        )
    };
    Ok(ErrorTable {
        title,
        joints,
        columns,
        notes,
    })
}

/// One line about the controller's health and timing, for the terminal.
pub fn health_line(s: &Summary) -> String {
    let h = &s.health;
    let mut out = match &s.step_time_us {
        Some(t) => format!(
            "control step: p50 {:.1} us, p99 {:.1} us, max {:.1} us",
            t.p50, t.p99, t.max
        ),
        None => "control step: none ran".to_string(),
    };
    if h.steps > 0 {
        let _ = write!(
            out,
            "\nhealth: {} steps, {} cold, {} fallbacks, {} safe; max CARE residual {:.1e}, max Lyapunov residual {:.1e}",
            h.steps, h.cold_steps, h.fallbacks, h.safe_steps, h.max_care_residual, h.max_lyapunov_residual
        );
    }
    let g = &s.gain;
    if h.steps > 0 {
        let _ = write!(out, "\n{}", gain_line(g));
    }
    if let Some(e) = &h.first_error {
        let _ = write!(out, "\nfirst step error: {e}");
    }
    if let Some(m) = &s.margins {
        let _ = write!(out, "\n{}", super::margins::margins_line(m));
    }
    if let Some(o) = &s.open_loop {
        let _ = write!(
            out,
            "\nopen loop: acceleration error {:.3} % of the peak desired acceleration",
            100.0 * o.relative_error
        );
    }
    out
}

/// The gain schedule and the gains the commands used, one line.
fn gain_line(g: &super::summary::GainSummary) -> String {
    let mut out = match g.schedule.as_str() {
        "two_rate" => format!(
            "gain: two-rate law, renewed every {} ticks from the state {} ticks earlier",
            g.period_ticks, g.latency_ticks
        ),
        _ => "gain: per-tick law (each tick solves its own gain)".to_string(),
    };
    if let Some(a) = &g.gain_age_ticks {
        let _ = write!(out, "; age p50 {} p99 {} max {} ticks", a.p50, a.p99, a.max);
    }
    let _ = write!(
        out,
        "; {} fresh, {} held, {} fallback",
        g.fresh_steps, g.held_steps, g.fallback_steps
    );
    out
}

/// `report.md` of a run: a heading, one line on the run, the final-error table.
pub fn run_markdown(s: &Summary, table: &ErrorTable) -> String {
    let mut out = format!("### {}\n\n", s.scenario);
    let status = match (&s.failure, s.health.safe_steps) {
        (Some(f), _) => format!("stopped early: {f}"),
        (None, 0) => format!("completed, t = {:.3} s", s.t_end),
        (None, k) => format!("completed with {k} safe-command steps"),
    };
    let _ = write!(out, "`{}`, law `{}`, {status}", s.scenario_file, s.law);
    if let Some(t) = &s.step_time_us {
        let _ = write!(
            out,
            "; control step p50 {:.0} us, p99 {:.0} us, max {:.0} us",
            t.p50, t.p99, t.max
        );
    }
    let h = &s.health;
    if h.steps > 0 {
        let _ = write!(
            out,
            "; CARE: cold steps {}, fallbacks {}, max residual {:.1e}",
            h.cold_steps, h.fallbacks, h.max_care_residual
        );
        if s.gain.schedule == "two_rate" {
            let _ = write!(out, "; {}", gain_line(&s.gain));
        }
    }
    if let Some(o) = &s.open_loop {
        let _ = write!(
            out,
            "; acceleration error (end of hold) {:.2} % of the peak desired acceleration",
            100.0 * o.relative_error
        );
    }
    let _ = write!(
        out,
        ".\n\nFinal error q(t) - q_ref at t = {:.3} s:\n\n",
        s.t_end
    );
    out += &table.markdown();
    for n in &table.notes {
        let _ = write!(out, "\n{n}\n");
    }
    out
}
