//! `run.html`: a self-contained animation of a run (no network, no CDN). The run record is
//! embedded as JSON in a `<script type="application/json">` element and an inline script
//! draws it on a `<canvas>`: particles, the true and the MAP robot (body and heading), the
//! plan of the step, obstacles and their barrier ellipses (per-step obstacles when the record
//! has them), landmarks, the goal region and the goal probability, with play/pause, a time
//! slider (`#slider`) and a speed control.
//!
//! For tests the page exposes its state on `<body>`: `data-frame` (the step drawn),
//! `data-hash` (FNV-1a of the canvas pixels), `data-drawn` (frames drawn, also
//! `window.slapDrawn`), `data-errors` (script errors caught by `window.onerror`, whose
//! messages go into `#errors`) and `data-ready="1"` once set up; `?frame=N` opens step `N`
//! paused.

use crate::sim::RunRecord;
use crate::{Error, Result};
use serde::Serialize;
use std::path::Path;

const TEMPLATE: &str = include_str!("run_template.html");

/// Viewer options embedded next to the record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct HtmlOptions {
    /// Goal-probability threshold drawn in the probability strip (the scenario's
    /// `goal.probability`), if known.
    pub threshold: Option<f64>,
}

/// JSON safe to embed in a `<script>` element: every `<`, `>` and `&` (which JSON allows
/// only inside strings) becomes its `\u00XX` escape, so no `</script>` or `<!--` can end or
/// alter the element, and `JSON.parse` still gives the same value.
///
/// ```
/// let s = slap::output::html::script_safe_json(r#"{"name":"</script><b>&"}"#);
/// assert_eq!(s, r#"{"name":"\u003c/script\u003e\u003cb\u003e\u0026"}"#);
/// ```
pub fn script_safe_json(json: &str) -> String {
    let mut out = String::with_capacity(json.len() + json.len() / 64);
    for c in json.chars() {
        match c {
            '<' => out.push_str("\\u003c"),
            '>' => out.push_str("\\u003e"),
            '&' => out.push_str("\\u0026"),
            // Valid in JSON, but line terminators in older JavaScript string literals.
            '\u{2028}' => out.push_str("\\u2028"),
            '\u{2029}' => out.push_str("\\u2029"),
            _ => out.push(c),
        }
    }
    out
}

/// Text escaped for HTML element content (`&`, `<`, `>`, `"`, `'`).
fn html_text(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&#39;")
}

fn json(value: &impl Serialize) -> Result<String> {
    serde_json::to_string(value)
        .map(|s| script_safe_json(&s))
        .map_err(|e| Error::InvalidInput(format!("run record as JSON: {e}")))
}

/// Fills `{{MARK}}` placeholders of the template in order, each exactly once.
fn fill(template: &str, parts: &[(&str, &str)]) -> Result<String> {
    let mut out = String::new();
    let mut rest = template;
    for (mark, value) in parts {
        let (head, tail) = rest.split_once(mark).ok_or_else(|| {
            Error::InvalidInput(format!("HTML template: placeholder {mark} missing"))
        })?;
        out.push_str(head);
        out.push_str(value);
        rest = tail;
    }
    out.push_str(rest);
    Ok(out)
}

/// The page for `run`.
///
/// # Errors
/// [`Error::InvalidInput`] if the record cannot be serialised.
pub fn run_html(run: &RunRecord, options: &HtmlOptions) -> Result<String> {
    let title = html_text(&format!("slap: {} (seed {})", run.scenario, run.seed));
    fill(
        TEMPLATE,
        &[
            ("{{TITLE}}", &title),
            ("{{DATA}}", &json(run)?),
            ("{{OPTIONS}}", &json(options)?),
        ],
    )
}

/// Writes [`run_html`] to `path` atomically.
///
/// # Errors
/// Serialisation and I/O errors.
pub fn write_run_html(run: &RunRecord, options: &HtmlOptions, path: &Path) -> Result<()> {
    crate::files::write_atomic(path, run_html(run, options)?.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn template_has_each_placeholder_once_in_order() {
        for mark in ["{{TITLE}}", "{{DATA}}", "{{OPTIONS}}"] {
            assert_eq!(TEMPLATE.matches(mark).count(), 1, "{mark}");
        }
        let page = fill(
            TEMPLATE,
            &[
                ("{{TITLE}}", "T"),
                ("{{DATA}}", "{}"),
                ("{{OPTIONS}}", "{}"),
            ],
        )
        .unwrap();
        assert!(!page.contains("{{"));
        assert!(page.contains(r#"<script type="application/json" id="slap-run">{}</script>"#));
        // Self-contained: no external resources.
        for needle in ["src=\"http", "href=\"http", "<link", "import ", "fetch("] {
            assert!(!page.contains(needle), "{needle}");
        }
    }

    #[test]
    fn escaped_json_parses_to_the_same_value() {
        let v = serde_json::json!({"a": "</script><!-- & \u{2028} >", "b": [1.5, null]});
        let text = script_safe_json(&v.to_string());
        assert!(!text.contains('<') && !text.contains('>') && !text.contains('&'));
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, v);
        assert_eq!(html_text("a<b>&\"'"), "a&lt;b&gt;&amp;&quot;&#39;");
    }
}
