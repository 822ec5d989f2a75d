//! The browser assets, embedded so the study runs offline from one binary.

use axum::extract::Path;
use axum::http::header::{CACHE_CONTROL, CONTENT_TYPE};
use axum::response::{IntoResponse, Response};

use crate::error::StudyError;
use crate::study_file::{Design, MAX_SHORT_TEXT_CHARS, Question, QuestionKind, render_text};

/// The welcome page (and the whole single-page study).
pub const INDEX_HTML: &str = include_str!("../assets/index.html");
/// The study's script.
pub const APP_JS: &str = include_str!("../assets/app.js");
/// The study's style sheet.
pub const STYLE_CSS: &str = include_str!("../assets/style.css");
/// The admin pages' script (login, logout, resume links).
pub const ADMIN_JS: &str = include_str!("../assets/admin.js");
/// The admin pages' style sheet.
pub const ADMIN_CSS: &str = include_str!("../assets/admin.css");
/// The site icon.
pub const FAVICON_SVG: &str = include_str!("../assets/favicon.svg");

fn asset_response(content_type: &'static str, body: &'static str) -> Response {
    // no-cache: after an update, a returning participant must not run a stale script.
    (
        [(CONTENT_TYPE, content_type), (CACHE_CONTROL, "no-cache")],
        body,
    )
        .into_response()
}

/// `GET /`: the page of this study (texts and survey filled in at start).
pub async fn index(axum::extract::State(state): axum::extract::State<crate::AppState>) -> Response {
    (
        [
            (CONTENT_TYPE, "text/html; charset=utf-8"),
            (CACHE_CONTROL, "no-cache"),
        ],
        state.index_html().to_string(),
    )
        .into_response()
}

/// The study page for `design`: its title, texts (Markdown rendered to safe HTML, see
/// [`render_text`]), the consent box when it has a consent text, and its survey as a form
/// whose every element carries its question's id and kind for the script.
pub fn render_index(design: &Design) -> String {
    let t = &design.texts;
    let text = |body: &str| render_text(t.format, body);
    let consent = match &t.consent {
        None => String::new(),
        Some(c) => format!(
            "<section id=\"consent-box\" class=\"consent\" aria-labelledby=\"consent-title\">\
             <h2 id=\"consent-title\">Consent</h2>{}<label class=\"consent-tick\">\
             <input type=\"checkbox\" id=\"consent\" name=\"consent\" required> I have read \
             this and agree to take part.</label></section>",
            text(c)
        ),
    };
    let title = html_escape::encode_text(&design.title);
    INDEX_HTML
        .replace("<!--@title-->", &title)
        .replace(
            "<!--@welcome-->",
            &(text(&t.welcome) + &text(&t.instructions)),
        )
        .replace("<!--@consent-->", &consent)
        .replace("<!--@survey-->", &survey_form(&design.survey))
        .replace("<!--@thanks-->", &text(&t.thanks))
}

/// The labels of the paper's strategy checkboxes.
const STRATEGY_LABELS: [(&str, &str); 3] = [
    ("coverage", "Cover the whole area evenly"),
    ("maxima", "Find the places with the most algae"),
    (
        "boundaries",
        "Find the boundaries between high and low algae",
    ),
];

fn survey_form(questions: &[Question]) -> String {
    use std::fmt::Write as _;
    let esc = |s: &str| html_escape::encode_double_quoted_attribute(s).into_owned();
    let mut h = String::new();
    for q in questions {
        let id = esc(&q.id);
        let prompt = html_escape::encode_text(&q.prompt);
        let req = if q.required {
            " <span class=\"hint\">(required)</span>"
        } else {
            ""
        };
        let kind = match &q.kind {
            QuestionKind::Strategies => "strategies",
            QuestionKind::FreeText => "free_text",
            QuestionKind::ShortText => "short_text",
            QuestionKind::SingleChoice { .. } => "single_choice",
            QuestionKind::MultipleChoice { .. } => "multiple_choice",
            QuestionKind::Number { .. } => "number",
            QuestionKind::Likert { .. } => "likert",
        };
        let _ = write!(
            h,
            "<div class=\"question\" data-qid=\"{id}\" data-kind=\"{kind}\">"
        );
        let boxes = |h: &mut String, input: &str, options: &[String]| {
            for (i, o) in options.iter().enumerate() {
                let _ = write!(
                    h,
                    "<label><input type=\"{input}\" name=\"q-{id}\" id=\"survey-{id}-{i}\" \
                     value=\"{}\"> {}</label>",
                    esc(o),
                    html_escape::encode_text(o)
                );
            }
        };
        match &q.kind {
            QuestionKind::FreeText => {
                let _ = write!(
                    h,
                    "<label for=\"survey-{id}\">{prompt}{req}</label>\
                     <textarea id=\"survey-{id}\" rows=\"5\" maxlength=\"{}\"></textarea>",
                    crate::codes::MAX_TEXT_CHARS
                );
            }
            QuestionKind::ShortText => {
                let _ = write!(
                    h,
                    "<label for=\"survey-{id}\">{prompt}{req}</label>\
                     <input id=\"survey-{id}\" type=\"text\" maxlength=\"{MAX_SHORT_TEXT_CHARS}\">"
                );
            }
            QuestionKind::Number { min, max } => {
                let _ = write!(
                    h,
                    "<label for=\"survey-{id}\">{prompt}{req}</label>\
                     <input id=\"survey-{id}\" type=\"number\" min=\"{min}\" max=\"{max}\" step=\"any\">"
                );
            }
            QuestionKind::Strategies => {
                let _ = write!(
                    h,
                    "<fieldset class=\"strategies\"><legend>{prompt} (tick all that apply){req}</legend>"
                );
                for (value, label) in STRATEGY_LABELS {
                    let _ = write!(
                        h,
                        "<label><input type=\"checkbox\" id=\"strategy-{value}\" name=\"q-{id}\" \
                         value=\"{value}\"> {label}</label>"
                    );
                }
                let _ = write!(
                    h,
                    "<label><input type=\"checkbox\" id=\"strategy-other\" name=\"q-{id}\" \
                     value=\"other\"> Other:</label><input id=\"survey-other\" class=\"other\" \
                     type=\"text\" maxlength=\"{}\" aria-label=\"Other strategy\" disabled></fieldset>",
                    crate::codes::MAX_TEXT_CHARS
                );
            }
            QuestionKind::SingleChoice { options } | QuestionKind::MultipleChoice { options } => {
                let input = if matches!(q.kind, QuestionKind::SingleChoice { .. }) {
                    "radio"
                } else {
                    "checkbox"
                };
                let _ = write!(h, "<fieldset><legend>{prompt}{req}</legend>");
                boxes(&mut h, input, options);
                h.push_str("</fieldset>");
            }
            QuestionKind::Likert { points, low, high } => {
                let points: Vec<String> = (1..=*points).map(|k| k.to_string()).collect();
                let _ = write!(
                    h,
                    "<fieldset class=\"likert\"><legend>{prompt}{req}</legend>\
                     <span class=\"likert-end\">{}</span>",
                    html_escape::encode_text(low)
                );
                boxes(&mut h, "radio", &points);
                let _ = write!(
                    h,
                    "<span class=\"likert-end\">{}</span></fieldset>",
                    html_escape::encode_text(high)
                );
            }
        }
        h.push_str("</div>");
    }
    h
}

/// `GET /assets/{file}`.
pub async fn asset(Path(file): Path<String>) -> Response {
    match file.as_str() {
        "app.js" => asset_response("text/javascript; charset=utf-8", APP_JS),
        "style.css" => asset_response("text/css; charset=utf-8", STYLE_CSS),
        "admin.js" => asset_response("text/javascript; charset=utf-8", ADMIN_JS),
        "admin.css" => asset_response("text/css; charset=utf-8", ADMIN_CSS),
        "favicon.svg" => asset_response("image/svg+xml", FAVICON_SVG),
        _ => StudyError::NotFound(format!("no asset {file:?}")).into_response(),
    }
}

/// `GET /favicon.ico`: the SVG icon (browsers ask for this address whatever the page links).
pub async fn favicon() -> Response {
    asset_response("image/svg+xml", FAVICON_SVG)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study_file::{QuestionKind, parse_study_file};

    /// A study file is the researcher's, but what it says reaches every participant's page:
    /// titles, prompts and options are text, never markup.
    #[test]
    fn a_study_files_title_prompts_and_options_cannot_inject_markup() {
        let mut d = Design::paper();
        d.title = "<script>alert(1)</script>".into();
        d.survey = parse_study_file("s", crate::study_file::STUDY_TEMPLATE)
            .unwrap()
            .design
            .survey;
        d.survey[0].prompt = "<img src=x onerror=alert(1)>".into();
        d.survey[3].kind = QuestionKind::SingleChoice {
            options: vec!["\"><script>x()</script>".into(), "b".into()],
        };
        d.texts.thanks = "<iframe src=//evil.test></iframe>".into();
        let page = render_index(&d);
        for bad in ["<script>alert", "<img src=x", "\"><script>", "<iframe"] {
            assert!(!page.contains(bad), "{bad} passed into the page");
        }
        assert!(page.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
        assert!(page.contains("&lt;iframe"));
        assert!(!page.contains("<!--@"), "every marker is filled");
        assert_eq!(
            page.matches("<script").count(),
            1,
            "only the page's own script tag"
        );
    }
}
