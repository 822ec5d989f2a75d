//! The report as one self-contained HTML page: tables as HTML, figures as inline SVG,
//! every text from the data escaped, and nothing loaded from the network.

use std::fmt::Write as _;

/// Escapes text for HTML content and double- or single-quoted attributes.
pub fn esc(s: &str) -> String {
    html_escape::encode_quoted_attribute(s).into_owned()
}

/// A number with `d` decimals, or an en dash for a missing or non-finite value.
pub fn num(v: Option<f64>, d: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.d$}"),
        _ => "\u{2013}".into(),
    }
}

/// A p-value: three significant digits, small ones in exponent form.
pub fn pval(p: f64) -> String {
    if !p.is_finite() {
        "\u{2013}".into()
    } else if p == 0.0 {
        "0".into()
    } else if p < 1e-3 {
        format!("{p:.2e}")
    } else {
        format!("{p:.3}")
    }
}

/// An HTML table from a caption, headers and rows of already-escaped cells.
pub fn table(caption: &str, headers: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<div class=\"wide\"><table>");
    let _ = write!(s, "<caption>{caption}</caption><thead><tr>");
    for h in headers {
        let _ = write!(s, "<th>{}</th>", esc(h));
    }
    s.push_str("</tr></thead><tbody>");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{c}</td>");
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table></div>");
    s
}

/// A figure: the SVG inline (its XML prolog dropped), a caption and links to the files.
pub fn figure(svg: &str, caption: &str, stem: &str) -> String {
    let body = svg
        .find("<svg")
        .map_or(svg, |i| &svg[i..])
        .replace("<script", "&lt;script");
    format!(
        "<figure>{body}<figcaption>{} <a href=\"{s}.svg\">SVG</a> <a href=\"{s}.png\">PNG</a></figcaption></figure>",
        esc(caption),
        s = esc(stem)
    )
}

/// The page around `body`.
pub fn page(title: &str, body: &str) -> String {
    format!(
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\">\
<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
<title>{t}</title><style>{CSS}</style></head><body><h1>{t}</h1>{body}</body></html>\n",
        t = esc(title)
    )
}

const CSS: &str = "body{font-family:system-ui,sans-serif;max-width:1200px;margin:1.5em auto;\
padding:0 1em;line-height:1.45;color:#111}table{border-collapse:collapse;margin:1em 0}\
caption{text-align:left;font-weight:600;padding:.3em 0}td,th{border:1px solid #bbb;\
padding:.2em .5em;text-align:right}.wide{overflow-x:auto}th{background:#eee}td:first-child,td:nth-child(2)\
{text-align:left}figure{margin:1.5em 0}figure svg{max-width:100%;height:auto}\
figcaption{font-size:.92em;color:#333}.note{background:#fff6d5;border:1px solid #e0c060;\
padding:.6em .8em}code{background:#f3f3f3;padding:0 .2em}";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_scripts_in_figures_are_inert() {
        assert_eq!(esc("<b a=\"x\">&'"), "&lt;b a=&quot;x&quot;&gt;&amp;&#x27;");
        let f = figure(
            "<?xml version=\"1.0\"?><svg><script>x</script></svg>",
            "c<",
            "f/a",
        );
        assert!(
            !f.contains("<?xml") && !f.contains("<script") && f.contains("c&lt;"),
            "{f}"
        );
        assert_eq!(num(Some(1.23456), 3), "1.235");
        assert_eq!(num(None, 3), "\u{2013}");
        assert_eq!(pval(0.0625), "0.062");
        assert_eq!(pval(2.5e-5), "2.50e-5");
    }
}
