//! report.html: one self-contained page per run (no network: the data, the style and the
//! script are inlined) that animates the cable in plan and in elevation, with the depth and
//! tension panels, a cursor at the current time, the worst moments one click away and, for a
//! plan, its checks; for an ensemble, the envelopes and the pass fraction.
//!
//! The page's size is bounded whatever the run's length: at most [`MAX_FRAMES`] shapes (the
//! output times thinned evenly by [`crate::sim::Frames`]), each of at most [`MAX_NODES`] nodes
//! (every k-th node and the tail), and at most [`MAX_POINTS`] points per time-series line;
//! positions are written to 0.1 m, depths to 0.01 m, tensions to 1 N.

mod data;

use std::path::Path;

pub use data::{shown_run, Band, EnsembleFlight, Line, Panel, Report, Worst};

/// The most cable shapes a report animates.
pub const MAX_FRAMES: usize = 240;
/// The most nodes drawn of one shape.
pub const MAX_NODES: usize = 160;
/// The most points of one line of a time-series panel.
pub const MAX_POINTS: usize = 1500;

const PAGE: &str = include_str!("page.html");
const STYLE: &str = include_str!("page.css");
const SCRIPT: &str = include_str!("page.js");

/// The page of `report`: the template with its style, script and data inlined.
pub fn html(report: &Report) -> String {
    let data = serde_json::to_string(report).unwrap_or_else(|_| "{}".into());
    // No `<` at all inside the script element (`</script` would end it, `<!--` could change how
    // it ends): JSON has `<` only inside strings, where `\u003c` reads back the same.
    let data = data.replace('<', "\\u003c");
    // Split first, so that nothing in the title or the data is taken for a placeholder.
    let (head, tail) = PAGE.split_once("{{DATA}}").unwrap_or((PAGE, ""));
    let head = head.replace("/*{{STYLE}}*/", STYLE).replace("{{TITLE}}", &escape(&report.title));
    [head, data, tail.replace("/*{{SCRIPT}}*/", SCRIPT)].concat()
}

/// Writes `report` as DIR/report.html.
pub fn write(dir: &Path, report: &Report) -> std::io::Result<()> {
    std::fs::write(dir.join("report.html"), html(report))
}

/// One row of a survey's overview: a line change and where its own page is.
#[derive(Clone, Debug)]
pub struct SurveyTurnRow {
    /// `L1 to L2`.
    pub name: String,
    /// Start and end, UTC.
    pub utc: [String; 2],
    /// The maneuver, s.
    pub maneuver_s: f64,
    /// `verified`, `not verified: ...` or `failed: ...`.
    pub verdict: String,
    /// Passed.
    pub passed: bool,
    /// The smallest depth margin, m.
    pub smallest_depth_margin_m: Option<f64>,
    /// Its report page, relative to the survey's (`None` without a plan).
    pub page: Option<String>,
}

/// A survey's overview page: its chart (survey.svg, inlined) and every line change with its
/// verdict and margin, linking to the turn's own report (which animates its cable).
pub fn survey_html(title: &str, subtitle: &str, chart_svg: &str, turns: &[SurveyTurnRow]) -> String {
    let mut rows = String::new();
    for t in turns {
        let name = match &t.page {
            Some(p) => format!("<a href=\"{}\">{}</a>", escape(p), escape(&t.name)),
            None => escape(&t.name),
        };
        rows.push_str(&format!(
            "<tr class=\"{}\" data-turn=\"{}\"><td>{name}</td><td>{}</td><td>{}</td><td class=\"num\">{:.1} s</td><td class=\"num\">{}</td><td>{}</td></tr>\n",
            if t.passed { "" } else { "fail" },
            escape(&t.name),
            escape(&t.utc[0]),
            escape(&t.utc[1]),
            t.maneuver_s,
            t.smallest_depth_margin_m.map_or("–".into(), |m| format!("{m:.2} m")),
            escape(&t.verdict)
        ));
    }
    // The chart is towcable's own SVG; only its XML declaration, if any, is dropped.
    let chart = chart_svg.trim_start_matches(|c| c != '<').trim();
    let chart = chart.strip_prefix("<?xml").map_or(chart, |rest| rest.split_once("?>").map_or(rest, |x| x.1));
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{t}</title>\n<style>\n{STYLE}\n.chart svg {{ display: block; width: 100%; height: auto; }}\n</style>\n</head>\n<body data-frame=\"0\">\n<header id=\"head\"><h1 id=\"title\">{t}</h1><p id=\"subtitle\">{sub}</p></header>\n<main id=\"panels\">\n<section class=\"panel wide\" id=\"chart-panel\"><h2>Chart</h2><div class=\"chart\">{chart}</div></section>\n<section class=\"panel wide\" id=\"turns-panel\"><h2>Line changes</h2><div class=\"table-wrap\"><table id=\"turns\"><thead><tr><th>turn</th><th>start (UTC)</th><th>end (UTC)</th><th>maneuver</th><th>smallest depth margin</th><th>verdict</th></tr></thead><tbody>\n{rows}</tbody></table></div></section>\n</main>\n<footer>towcable survey report: each turn's page animates its cable; nothing is fetched.</footer>\n</body>\n</html>\n",
        t = escape(title),
        sub = escape(subtitle),
    )
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The data cannot end its script element early, and the title is escaped.
    #[test]
    fn data_and_title_are_escaped() {
        let mut r = Report::new("simulate", "a <b> & \"c\"");
        r.subtitle = "</script><script>alert(1)</script>".into();
        let page = html(&r);
        assert_eq!((page.matches("</script>").count(), page.matches("<script").count()), (2, 2));
        assert!(page.contains("\\u003c/script>\\u003cscript>alert(1)"));
        assert!(page.contains("<title>a &lt;b&gt; &amp; &quot;c&quot;</title>"));
        assert!(!page.contains("{{"), "a placeholder is left");
        // A title that reads like a placeholder stays text.
        let page = html(&Report::new("simulate", "{{DATA}}"));
        assert!(page.contains("<title>{{DATA}}</title>") && page.matches("{{DATA}}").count() == 2);
    }
}
