//! One self-contained HTML page per run, comparison, rehearsal or campaign (`sms-sim view`,
//! issue 27): the robot in 3D ([`scene`]), the tables and the charts ([`charts`]), and the page's
//! scripts, all in one file that opens offline from disk. Nothing is fetched: the JavaScript
//! libraries (`plant-sim/vendor/`, pinned, with their licences) and the page's own code are
//! inlined, the data is one JSON block, and a Content-Security-Policy of `default-src 'none'`
//! makes the browser refuse any request the page might still try (and report it: the page
//! lists it in `smsView.errors`).
//!
//! The page's contract with its tests (`window.smsView`): `ready`, `readyMs`, `errors`,
//! `tracks()`, `seekFrame(track, k)`, `poses(track)` (each link's and tool's `matrixWorld`, as
//! the page draws it), `setCamera(eye, target, fov)`, `viewport()`.

pub mod campaign;
pub mod charts;
pub mod encode;
pub mod run;
pub mod scene;

use charts::Chart;
use scene::{SceneModel, Track};
use serde::Serialize;
use std::path::Path;

const TEMPLATE: &str = include_str!("page.html");
const APP_JS: &str = include_str!("app.js");
const APP_CSS: &str = include_str!("app.css");
const THREE_JS: &str = include_str!("../../../vendor/three.bundle.min.js");
const UPLOT_JS: &str = include_str!("../../../vendor/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("../../../vendor/uPlot.min.css");

/// The licences of the inlined libraries, copied into the page beside them.
const LICENCES: [(&str, &str); 2] = [
    (
        "three.js 0.187.0",
        include_str!("../../../vendor/three.LICENSE"),
    ),
    (
        "uPlot 1.6.32",
        include_str!("../../../vendor/uPlot.LICENSE"),
    ),
];

/// What a page shows.
#[derive(Clone, Debug, Serialize)]
pub struct Page {
    pub title: String,
    /// One line under the title (the scenario file, the law, the outcome).
    pub subtitle: String,
    /// "run", "compare", "hil" or "campaign".
    pub kind: String,
    /// The robot, when the page animates one.
    pub scene: Option<SceneModel>,
    /// The animated robots: the first is the page's run, a second one is drawn translucent.
    pub tracks: Vec<Track>,
    /// The target pose, drawn as a ghost.
    pub target: Option<Track>,
    pub sections: Vec<Section>,
    /// A campaign's headline numbers (pass rate, bounds, worst runs), for scripts and tests.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub campaign: Option<campaign::CampaignFacts>,
}

/// One block of the panel beside the robot.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Section {
    /// HTML made by this crate (every value in it escaped with [`escape_html`]).
    Html {
        title: String,
        html: String,
    },
    Chart(Chart),
}

impl Section {
    pub fn html(title: &str, html: String) -> Self {
        Section::Html {
            title: title.to_string(),
            html,
        }
    }
}

/// `s` with `& < > " '` escaped, for HTML text and attribute values.
pub fn escape_html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Lines of text as HTML paragraphs, escaped.
pub fn paragraphs(lines: &str) -> String {
    lines
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| format!("<p>{}</p>\n", escape_html(l)))
        .collect()
}

/// A plain HTML table, every cell escaped; columns from `numeric_from` on are right-aligned.
pub fn html_table(headers: &[&str], rows: &[Vec<String>], numeric_from: usize) -> String {
    let cell = |tag: &str, k: usize, text: &str| {
        let class = if k >= numeric_from {
            " class=\"num\""
        } else {
            ""
        };
        format!("<{tag}{class}>{}</{tag}>", escape_html(text))
    };
    let mut out = String::from("<table class=\"plain\"><thead><tr>");
    for (k, h) in headers.iter().enumerate() {
        out += &cell("th", k, h);
    }
    out += "</tr></thead><tbody>\n";
    for r in rows {
        out += "<tr>";
        for (k, c) in r.iter().enumerate() {
            out += &cell("td", k, c);
        }
        out += "</tr>\n";
    }
    out + "</tbody></table>\n"
}

/// JSON safe inside `<script type="application/json">`: no `</` (so no `</script>`) and no
/// `<!--`, both written with the JSON escape `\/` or `\u003c`.
fn script_safe_json(json: &str) -> String {
    json.replace("</", "<\\/").replace("<!--", "\\u003c!--")
}

impl Page {
    /// The whole page, one HTML document.
    pub fn html(&self) -> Result<String, String> {
        let data = serde_json::to_string(self).map_err(|e| format!("page data: {e}"))?;
        let licences: String = LICENCES
            .iter()
            .map(|(name, text)| format!("<h3>{}</h3><pre>{}</pre>\n", name, escape_html(text)))
            .collect();
        let parts: [(&str, String); 8] = [
            ("TITLE", escape_html(&self.title)),
            ("APP_CSS", APP_CSS.to_string()),
            ("UPLOT_CSS", UPLOT_CSS.to_string()),
            ("LICENCES", licences),
            ("DATA", script_safe_json(&data)),
            ("THREE_JS", THREE_JS.to_string()),
            ("UPLOT_JS", UPLOT_JS.to_string()),
            ("APP_JS", APP_JS.to_string()),
        ];
        // One pass over the template, markers in order, so that no inserted text is searched.
        let mut out =
            String::with_capacity(TEMPLATE.len() + parts.iter().map(|p| p.1.len()).sum::<usize>());
        let mut rest = TEMPLATE;
        for (name, text) in parts {
            let marker = format!("/*@{name}@*/");
            let (head, tail) = rest
                .split_once(&marker)
                .ok_or_else(|| format!("page template: no marker {marker} (in this order)"))?;
            out.push_str(head);
            out.push_str(&text);
            rest = tail;
        }
        out.push_str(rest);
        Ok(out)
    }

    /// Write the page to `path` (through a temporary name: no half-written page is left).
    pub fn write(&self, path: &Path) -> Result<usize, String> {
        let html = self.html()?;
        super::write_atomic(path, html.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
        Ok(html.len())
    }
}

/// The vendored scripts contain nothing that would end their `<script>` element early.
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inlined_scripts_cannot_close_their_element() {
        for (name, text) in [("three", THREE_JS), ("uPlot", UPLOT_JS), ("app", APP_JS)] {
            let lower = text.to_ascii_lowercase();
            assert!(!lower.contains("</script"), "{name}");
            assert!(!lower.contains("<!--"), "{name}");
        }
        let json = script_safe_json(r#"{"a":"</script><!--x"}"#);
        assert!(!json.contains("</") && !json.contains("<!--"));
        let back: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(back["a"], "</script><!--x");
    }

    #[test]
    fn escaping_covers_markup() {
        assert_eq!(
            escape_html(r#"<a href="x">'&'</a>"#),
            "&lt;a href=&quot;x&quot;&gt;&#39;&amp;&#39;&lt;/a&gt;"
        );
    }
}
