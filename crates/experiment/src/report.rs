//! One self-contained HTML page for a person to read: headings, plain
//! paragraphs, tables and figures, with every figure embedded as a base64
//! PNG so the page opens anywhere, offline, as a single file. The demo, the
//! validation and `walkertrack report` (`review::report`) decide what goes on
//! their page; this module only owns how
//! a page is written.

use std::fmt::Write as _;
use std::path::Path;

use crate::ExperimentError;

/// A page being written, section by section.
pub struct Page {
    html: String,
}

/// Readable on a laptop and in print: one column, system fonts, figures
/// scaled to the column.
const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;\
max-width:980px;margin:2em auto;padding:0 1.2em;color:#222;line-height:1.5}\
h1{font-size:1.9em;margin-bottom:.2em}h2{margin-top:1.8em;border-bottom:1px solid #ccc;padding-bottom:.2em}\
.lead{font-size:1.1em;color:#444}.small{color:#666;font-size:.9em}\
table{border-collapse:collapse;margin:.8em 0}th,td{border:1px solid #ccc;padding:.3em .7em;text-align:left}\
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}\
.ok{color:#1a7f37;font-weight:600}.fail{color:#c62828;font-weight:600}\
.figs{display:flex;flex-wrap:wrap;gap:1em}.figs figure{flex:1 1 440px;margin:0}\
figure{margin:1em 0}figure img{width:100%;height:auto;border:1px solid #ddd}\
figcaption{font-size:.92em;color:#555}";

impl Page {
    /// A page with its title and a first, larger paragraph.
    pub fn new(title: &str, lead: &str) -> Self {
        let mut html = String::from("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
        let _ = write!(
            html,
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{}</title><style>{STYLE}</style></head><body>\n<h1>{}</h1>\n<p class=\"lead\">{}</p>\n",
            escape(title),
            escape(title),
            escape(lead)
        );
        Self { html }
    }

    /// Appends a section heading (`<h2>`), `text` escaped.
    pub fn heading(&mut self, text: &str) {
        let _ = writeln!(self.html, "<h2>{}</h2>", escape(text));
    }

    /// Appends a paragraph, `text` escaped.
    pub fn paragraph(&mut self, text: &str) {
        let _ = writeln!(self.html, "<p>{}</p>", escape(text));
    }

    /// Appends a paragraph in small print (notes, provenance), `text` escaped.
    pub fn small(&mut self, text: &str) {
        let _ = writeln!(self.html, "<p class=\"small\">{}</p>", escape(text));
    }

    /// A table (without a header row if `header` is empty); cells that
    /// parse as numbers are right-aligned, cells `PASS` / `FAIL` are coloured.
    pub fn table(&mut self, header: &[&str], rows: &[Vec<String>]) {
        self.html += "<table>";
        if !header.is_empty() {
            self.html += "<tr>";
            for h in header {
                let _ = write!(self.html, "<th>{}</th>", escape(h));
            }
            self.html += "</tr>\n";
        }
        for row in rows {
            self.html += "<tr>";
            for cell in row {
                let class = match cell.as_str() {
                    "PASS" => " class=\"ok\"",
                    "FAIL" => " class=\"fail\"",
                    c if c.trim_start_matches(['-', '+', '<', '≤']).parse::<f64>().is_ok() => {
                        " class=\"num\""
                    }
                    _ => "",
                };
                let _ = write!(self.html, "<td{class}>{}</td>", escape(cell));
            }
            self.html += "</tr>\n";
        }
        self.html += "</table>\n";
    }

    /// Figures side by side (wrapping on narrow screens; one alone takes
    /// the column's width): each a PNG file read now and embedded, with its
    /// caption.
    pub fn figures(&mut self, figures: &[(&Path, &str)]) -> Result<(), ExperimentError> {
        self.html += "<div class=\"figs\">";
        for (path, caption) in figures {
            let bytes = std::fs::read(path).map_err(|source| ExperimentError::Io {
                path: path.to_path_buf(),
                action: "reading a figure for the report",
                source,
            })?;
            let _ = write!(
                self.html,
                "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>",
                escape(caption),
                base64(&bytes),
                escape(caption)
            );
        }
        self.html += "</div>\n";
        Ok(())
    }

    /// One figure from PNG bytes in memory, embedded, with its caption.
    pub fn image(&mut self, png: &[u8], caption: &str) {
        let _ = writeln!(
            self.html,
            "<div class=\"figs\"><figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure></div>",
            escape(caption),
            base64(png),
            escape(caption)
        );
    }

    /// Closes the page and writes it to `path`.
    pub fn write(mut self, path: &Path) -> Result<(), ExperimentError> {
        self.html += "</body></html>\n";
        crate::output::write_file(path, self.html.as_bytes(), true)
    }
}

/// The run's set-up as a section of `page`: `run` is a reconstruction's
/// `run` (the recording's `recording::RunMetadata::setup`): where the run
/// was made (simulator, hil, robot), from which software, how the
/// tracker started, and every key of its `[experiment]` record (species,
/// individual, site, date, temperature, light, floor, notes and the free
/// ones), as a table. A run without a record says so.
pub fn setup_section(page: &mut Page, run: &serde_json::Value) {
    use serde_json::Value;
    let text = |value: &Value| match value {
        Value::String(s) => s.clone(),
        Value::Null => "-".to_string(),
        other => other.to_string(),
    };
    page.heading("The run");
    let mut rows: Vec<Vec<String>> = vec![];
    if let Some(Value::Object(record)) = run.get("experiment") {
        for (key, value) in record {
            rows.push(vec![key.replace('_', " "), text(value)]);
        }
    }
    let recorded = !rows.is_empty();
    for (key, label) in [
        ("source", "recorded by"),
        ("software_version", "walkertrack"),
        ("seed", "seed"),
    ] {
        match run.get(key) {
            Some(Value::Null) | None => {}
            Some(value) => rows.push(vec![label.into(), text(value)]),
        }
    }
    if let Some(kind) = run
        .get("start")
        .and_then(|s| s.get("kind"))
        .and_then(Value::as_str)
    {
        let how = match kind {
            "centre" => "at the frame's centre",
            "pixel" => "at a pixel pointed at",
            "acquire" => "where the walker first moved",
            other => other,
        };
        rows.push(vec!["the tracker started".into(), how.into()]);
    }
    if let Some(latency) = run
        .get("tracker")
        .and_then(|t| t.get("latency_s"))
        .and_then(Value::as_f64)
    {
        rows.push(vec!["tracker latency".into(), format!("{latency} s")]);
    }
    page.table(&[], &rows);
    if !recorded {
        page.small(
            "The recording carries no [experiment] record (robot.toml's [experiment] table gives one).",
        );
    }
}

/// Text as HTML: the five characters that could open markup are escaped.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out += "&amp;",
            '<' => out += "&lt;",
            '>' => out += "&gt;",
            '"' => out += "&quot;",
            '\'' => out += "&#39;",
            c => out.push(c),
        }
    }
    out
}

/// Standard base64 (RFC 4648, with padding): a data URI needs nothing more,
/// and twenty lines spare a dependency.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(char::from(ALPHABET[((n >> (18 - 6 * i)) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_test_vectors() {
        for (input, want) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), want, "{input}");
        }
    }

    #[test]
    fn markup_in_text_is_escaped() {
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }
}
