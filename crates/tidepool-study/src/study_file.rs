//! The study file (`study.toml`, issue 12): a research group's own study — texts, fields,
//! rules, survey, conditions — checked before a server starts, every error naming the file,
//! line and key. [`STUDY_TEMPLATE`] holds the paper's study.
//!
//! [`Design`] is what participants meet beyond the fields and rules (texts, survey,
//! conditions); the built-in [`Design::paper`] is the paper's study without a consent page.

use serde::{Deserialize, Serialize};
use tidepool_core::error::FileError;
use tidepool_core::planner::Robot;
use toml::Spanned;

use crate::config::Order;

/// How a text of the study file is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TextFormat {
    /// Markdown, to be rendered to safe HTML (no raw HTML passes).
    #[default]
    Markdown,
    /// Plain text, shown as written.
    Plain,
}

/// `body` as HTML that is safe to put in a page: Markdown rendered with every piece of raw
/// HTML shown as text and every link or image address that is not http(s), mailto or
/// relative replaced by `#`; plain text escaped, one paragraph per blank-line block.
pub fn render_text(format: TextFormat, body: &str) -> String {
    use pulldown_cmark::{CowStr, Event, Parser, Tag};
    fn safe(url: CowStr<'_>) -> CowStr<'_> {
        let lower = url.trim().to_ascii_lowercase();
        let scheme = lower.split_once(':').map(|(s, _)| s);
        let relative = scheme.is_none_or(|s| s.contains('/') || s.contains('?') || s.contains('#'));
        if relative || matches!(scheme, Some("http" | "https" | "mailto")) {
            url
        } else {
            CowStr::Borrowed("#")
        }
    }
    match format {
        TextFormat::Plain => body
            .split("\n\n")
            .filter(|p| !p.trim().is_empty())
            .map(|p| format!("<p>{}</p>\n", html_escape::encode_text(p.trim())))
            .collect(),
        TextFormat::Markdown => {
            let events = Parser::new(body).map(|e| match e {
                Event::Html(h) | Event::InlineHtml(h) => Event::Text(h),
                Event::Start(Tag::Link {
                    link_type,
                    dest_url,
                    title,
                    id,
                }) => Event::Start(Tag::Link {
                    link_type,
                    dest_url: safe(dest_url),
                    title,
                    id,
                }),
                Event::Start(Tag::Image {
                    link_type,
                    dest_url,
                    title,
                    id,
                }) => Event::Start(Tag::Image {
                    link_type,
                    dest_url: safe(dest_url),
                    title,
                    id,
                }),
                other => other,
            });
            let mut html = String::new();
            pulldown_cmark::html::push_html(&mut html, events);
            html
        }
    }
}

/// The study's texts, each shown on its own page.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Texts {
    /// How every text is written.
    #[serde(default)]
    pub format: TextFormat,
    /// The first page.
    pub welcome: String,
    /// The consent text (a required checkbox follows it); `None`: no consent step (the
    /// paper's study, whose consent was taken on paper).
    #[serde(default)]
    pub consent: Option<String>,
    /// How to play.
    pub instructions: String,
    /// The last page.
    pub thanks: String,
}

/// What kind of answer a survey question takes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum QuestionKind {
    /// The paper's strategy checkboxes (coverage, maxima, boundaries, other).
    Strategies,
    /// A paragraph of free text.
    FreeText,
    /// A line of text.
    ShortText,
    /// One of `options`.
    SingleChoice {
        /// The choices, in order.
        options: Vec<String>,
    },
    /// Any of `options`.
    MultipleChoice {
        /// The choices, in order.
        options: Vec<String>,
    },
    /// A number in [min, max].
    Number {
        /// Smallest answer allowed.
        min: f64,
        /// Largest answer allowed.
        max: f64,
    },
    /// A point on a scale of `points` (2-11) between two labels.
    Likert {
        /// Points on the scale.
        points: usize,
        /// Label of the lowest point.
        low: String,
        /// Label of the highest point.
        high: String,
    },
}

/// One survey question.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Question {
    /// A short stable id (letters, digits, `_`): the export's column.
    pub id: String,
    /// The question as shown.
    pub prompt: String,
    /// Whether an answer is needed to finish.
    pub required: bool,
    /// What it asks for.
    pub kind: QuestionKind,
}

/// A question as written (unknown keys are refused by its kind, which takes the rest).
#[derive(Debug, Clone, Deserialize)]
struct QuestionFile {
    id: Spanned<String>,
    prompt: String,
    #[serde(default)]
    required: bool,
    #[serde(flatten)]
    kind: QuestionKind,
}

/// The name of the one condition of a study file that names none (the paper's).
pub use tidepool_core::record::UNASSISTED;

/// One condition of the study: unassisted, or assisted by a planner's suggestions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Condition {
    /// Its name in the export and the report.
    pub name: String,
    /// The planner whose suggested next waypoint the page shows, if any: a built-in one,
    /// `exec:CMD` or `py:MODULE:CLASS` (started afresh for each suggestion).
    pub assist: Option<Robot>,
    /// Relative share of participants, when assignment is between participants.
    pub share: u32,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConditionFile {
    name: Spanned<String>,
    assist: Option<Spanned<String>>,
    share: Option<Spanned<u32>>,
}

/// How participants get conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Assignment {
    /// Every participant meets every condition, on different fields, counterbalanced.
    Within,
    /// Each participant is in one condition, by the conditions' shares.
    Between,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenariosFile {
    folder: String,
    fields: Spanned<Vec<usize>>,
    practice: Option<bool>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFileRaw {
    title: Spanned<String>,
    texts: Texts,
    scenarios: ScenariosFile,
    budget: Option<Spanned<usize>>,
    max_waypoints: Option<Spanned<usize>>,
    order: Option<Order>,
    #[serde(default)]
    survey: Vec<QuestionFile>,
    #[serde(default)]
    condition: Vec<ConditionFile>,
    assignment: Option<Assignment>,
    group_by: Option<Spanned<String>>,
}

/// What participants meet beyond the fields and rules: title, texts, survey and conditions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// The study's title.
    pub title: String,
    /// Its pages' texts.
    pub texts: Texts,
    /// The survey, in order.
    pub survey: Vec<Question>,
    /// The conditions (at least one).
    pub conditions: Vec<Condition>,
    /// How participants get them.
    pub assignment: Assignment,
    /// The single-choice question the report groups participants by.
    pub group_by: Option<String>,
}

/// Survey answers by question id, as checked and stored (JSON values: a string for text and
/// single choice, a list for multiple choice, a number, a Likert point 1..=points, and
/// `{"chosen": [...], "other": "..."}` for the strategies question).
pub type Answers = serde_json::Map<String, serde_json::Value>;

/// Ids of the paper's own survey questions in [`STUDY_TEMPLATE`]; the built-in study asks
/// only these (the template adds the background questions).
const PAPER_QUESTIONS: [&str; 3] = ["strategy", "changed", "strategies"];

/// Longest short-text answer, characters.
pub const MAX_SHORT_TEXT_CHARS: usize = 200;

impl Design {
    /// The built-in study (no `--study`): the template's title and texts without a consent
    /// step, the paper's three survey questions and one unassisted condition.
    pub fn paper() -> Design {
        let mut d = parse_study_file("(built-in study)", STUDY_TEMPLATE)
            .expect("the template is a valid study file (tested)")
            .design;
        d.texts.consent = None;
        d.survey
            .retain(|q| PAPER_QUESTIONS.contains(&q.id.as_str()));
        d.group_by = None;
        d
    }

    /// The assisted conditions and their planners, by condition name (the report compares
    /// each with its planner alone).
    pub fn assists(&self) -> std::collections::BTreeMap<String, Robot> {
        self.conditions
            .iter()
            .filter_map(|c| Some((c.name.clone(), c.assist.clone()?)))
            .collect()
    }

    /// The condition participant `ordinal` (0-based, joining order) meets on the field at
    /// `index` of the study's field list. Within participants the conditions rotate over the
    /// fields and shift by one per participant, so over every C participants each field
    /// meets each condition equally often; between participants each gets one condition,
    /// in a fixed cycle that gives every condition its share.
    pub fn condition_for(&self, ordinal: u64, index: usize) -> &Condition {
        let n = self.conditions.len() as u64;
        match self.assignment {
            Assignment::Within => &self.conditions[((index as u64 + ordinal) % n) as usize],
            Assignment::Between => {
                let total: u64 = self.conditions.iter().map(|c| u64::from(c.share)).sum();
                let mut k = ordinal % total.max(1);
                for c in &self.conditions {
                    if k < u64::from(c.share) {
                        return c;
                    }
                    k -= u64::from(c.share);
                }
                &self.conditions[0]
            }
        }
    }

    /// The planner that assists in the condition called `name`, if it is an assisted one.
    pub fn assist(&self, name: &str) -> Option<&Robot> {
        self.conditions
            .iter()
            .find(|c| c.name == name)
            .and_then(|c| c.assist.as_ref())
    }

    /// Checks a participant's survey answers against the questions: every id known, every
    /// answer of its question's kind (choices among the options, numbers in range, text
    /// printable and not too long), every required question answered. Unanswered optional
    /// questions are left out. The error names the question.
    pub fn check_answers(&self, given: &Answers) -> crate::error::Result<Answers> {
        use crate::codes::{check_printable, normalise_answer};
        use crate::error::bad;
        use serde_json::Value;
        for id in given.keys() {
            if !self.survey.iter().any(|q| &q.id == id) {
                return Err(bad(format!("the survey has no question {id:?}")));
            }
        }
        let text = |id: &str, v: &Value, max: usize| -> crate::error::Result<String> {
            let s = v
                .as_str()
                .ok_or_else(|| bad(format!("question {id:?}: a text answer is expected")))?;
            let s = normalise_answer(&format!("the answer to {id:?}"), s)?;
            check_printable(
                &format!("the answer to {id:?}"),
                &s,
                max,
                max > MAX_SHORT_TEXT_CHARS,
            )?;
            Ok(s.trim().to_string())
        };
        let choices =
            |id: &str, v: &Value, options: &[String]| -> crate::error::Result<Vec<String>> {
                let list = v.as_array().ok_or_else(|| {
                    bad(format!("question {id:?}: a list of choices is expected"))
                })?;
                let mut out: Vec<String> = Vec::new();
                for c in list {
                    let c = c
                        .as_str()
                        .filter(|c| options.iter().any(|o| o == c))
                        .ok_or_else(|| {
                            bad(format!(
                                "question {id:?}: {c} is not one of its options ({})",
                                options.join(", ")
                            ))
                        })?;
                    if !out.iter().any(|o| o == c) {
                        out.push(c.to_string());
                    }
                }
                Ok(out)
            };
        let mut out = Answers::new();
        for q in &self.survey {
            let id = q.id.as_str();
            let value = match given.get(id) {
                None | Some(Value::Null) => None,
                Some(v) => {
                    let checked = match &q.kind {
                        QuestionKind::FreeText => {
                            Value::from(text(id, v, crate::codes::MAX_TEXT_CHARS)?)
                        }
                        QuestionKind::ShortText => Value::from(text(id, v, MAX_SHORT_TEXT_CHARS)?),
                        QuestionKind::Strategies => {
                            let options: Vec<String> = crate::session::STRATEGIES
                                .iter()
                                .map(|s| s.to_string())
                                .collect();
                            let obj = v.as_object().ok_or_else(|| {
                                bad(format!(
                                    "question {id:?}: {{\"chosen\": [...], \"other\": \"...\"}} is expected"
                                ))
                            })?;
                            if let Some(k) = obj.keys().find(|k| *k != "chosen" && *k != "other") {
                                return Err(bad(format!("question {id:?}: unknown part {k:?}")));
                            }
                            let chosen = choices(
                                id,
                                obj.get("chosen").unwrap_or(&Value::Array(vec![])),
                                &options,
                            )?;
                            let other = match obj.get("other") {
                                None | Some(Value::Null) => String::new(),
                                Some(o) => text(id, o, crate::codes::MAX_TEXT_CHARS)?,
                            };
                            serde_json::json!({"chosen": chosen, "other": other})
                        }
                        QuestionKind::SingleChoice { options } => {
                            let c = v.as_str().filter(|c| options.iter().any(|o| o == c));
                            let c = c.ok_or_else(|| {
                                bad(format!(
                                    "question {id:?}: {v} is not one of its options ({})",
                                    options.join(", ")
                                ))
                            })?;
                            Value::from(c)
                        }
                        QuestionKind::MultipleChoice { options } => {
                            Value::from(choices(id, v, options)?)
                        }
                        QuestionKind::Number { min, max } => {
                            let x = v.as_f64().filter(|x| x.is_finite() && x >= min && x <= max);
                            let x = x.ok_or_else(|| {
                                bad(format!(
                                    "question {id:?}: a number from {min} to {max} is expected"
                                ))
                            })?;
                            Value::from(x)
                        }
                        QuestionKind::Likert { points, .. } => {
                            let k = v.as_u64().filter(|k| (1..=*points as u64).contains(k));
                            let k = k.ok_or_else(|| {
                                bad(format!(
                                    "question {id:?}: a point from 1 to {points} is expected"
                                ))
                            })?;
                            Value::from(k)
                        }
                    };
                    let empty = match &checked {
                        Value::String(s) => s.is_empty(),
                        Value::Array(a) => a.is_empty(),
                        Value::Object(o) => {
                            o["chosen"].as_array().is_some_and(|a| a.is_empty())
                                && o["other"].as_str().is_some_and(str::is_empty)
                        }
                        _ => false,
                    };
                    (!empty).then_some(checked)
                }
            };
            match value {
                Some(v) => {
                    out.insert(id.to_string(), v);
                }
                None if q.required => {
                    return Err(bad(format!("please answer the question {:?}", q.prompt)));
                }
                None => {}
            }
        }
        Ok(out)
    }
}

/// A checked study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyFile {
    /// Texts, survey and conditions.
    pub design: Design,
    /// The scenario folder (relative to the study file's folder, or absolute).
    pub scenario_folder: String,
    /// The fields of that folder, by id, in the configured order.
    pub fields: Vec<usize>,
    /// Whether a practice field comes first.
    pub practice: bool,
    /// Cells a participant may reveal per field.
    pub budget: usize,
    /// Waypoints a participant may set per field.
    pub max_waypoints: usize,
    /// The order rule.
    pub order: Order,
}

fn plain_id(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Parses and checks a study file; `file` names it in errors, which carry the line and key.
pub fn parse_study_file(file: &str, text: &str) -> Result<StudyFile, FileError> {
    let raw: StudyFileRaw = toml::from_str(text)
        .map_err(|e| FileError::syntax(file, text, e.span().map(|s| s.start), e.message()))?;
    let err = |span: std::ops::Range<usize>, key: &str, msg: &str| {
        FileError::at(file, text, span.start, key, msg)
    };
    if raw.title.get_ref().trim().is_empty() {
        return Err(err(raw.title.span(), "title", "must not be empty"));
    }
    let fields = &raw.scenarios.fields;
    if fields.get_ref().is_empty() {
        return Err(err(
            fields.span(),
            "scenarios.fields",
            "must name at least one field",
        ));
    }
    let mut seen = Vec::new();
    for &f in fields.get_ref() {
        if f == 0 || seen.contains(&f) {
            return Err(err(
                fields.span(),
                "scenarios.fields",
                &format!("field {f}: ids are 1-based and each may appear once"),
            ));
        }
        seen.push(f);
    }
    let positive = |v: &Option<Spanned<usize>>, key: &str, default: usize| match v {
        Some(s) if *s.get_ref() == 0 => Err(err(s.span(), key, "must be at least 1")),
        Some(s) => Ok(*s.get_ref()),
        None => Ok(default),
    };
    let budget = positive(
        &raw.budget,
        "budget",
        tidepool_core::path::HUMAN_RULES.budget,
    )?;
    let max_waypoints = positive(
        &raw.max_waypoints,
        "max_waypoints",
        tidepool_core::path::HUMAN_RULES.max_waypoints,
    )?;
    // Ids and names: letters, digits and _, each used once.
    let fresh = |v: &Spanned<String>, taken: bool, key: &str, noun: &str| {
        let name = v.get_ref();
        if plain_id(name) && !taken {
            Ok(())
        } else {
            Err(err(
                v.span(),
                key,
                &format!("{name:?} must be a new {noun} of letters, digits and _"),
            ))
        }
    };
    let mut survey: Vec<Question> = Vec::new();
    for q in raw.survey {
        let id = q.id.get_ref();
        fresh(&q.id, survey.iter().any(|p| &p.id == id), "survey.id", "id")?;
        let bad = match &q.kind {
            QuestionKind::SingleChoice { options } | QuestionKind::MultipleChoice { options } => {
                (options.is_empty() || options.iter().any(|o| o.trim().is_empty()))
                    .then_some("options must be a list of non-empty choices")
            }
            QuestionKind::Number { min, max } => {
                (!(min.is_finite() && max.is_finite() && min <= max)).then_some("needs min <= max")
            }
            QuestionKind::Likert { points, .. } => {
                (!(2..=11).contains(points)).then_some("points must be 2 to 11")
            }
            _ => None,
        };
        if let Some(msg) = bad {
            return Err(err(q.id.span(), &format!("survey.{id}"), msg));
        }
        survey.push(Question {
            id: id.clone(),
            prompt: q.prompt,
            required: q.required,
            kind: q.kind,
        });
    }
    let assignment = raw.assignment.unwrap_or(Assignment::Within);
    let mut conditions: Vec<Condition> = Vec::new();
    for c in raw.condition {
        let name = c.name.get_ref();
        fresh(
            &c.name,
            conditions.iter().any(|d| &d.name == name),
            "condition.name",
            "name",
        )?;
        let assist = match &c.assist {
            Some(a) => match a.get_ref().parse::<Robot>() {
                Ok(Robot::Lattice) => {
                    let why = "the lattice floor cannot assist: it is no planner";
                    return Err(err(a.span(), "condition.assist", why));
                }
                Ok(robot) => Some(robot),
                Err(e) => return Err(err(a.span(), "condition.assist", &e.to_string())),
            },
            None => None,
        };
        let share = c.share.as_ref().map_or(1, |s| *s.get_ref());
        if share == 0 {
            let span = c.share.as_ref().map_or(c.name.span(), |s| s.span());
            return Err(err(
                span,
                "condition.share",
                &format!("condition {name:?} has share 0: no participant can get it"),
            ));
        }
        conditions.push(Condition {
            name: name.clone(),
            assist,
            share,
        });
    }
    if conditions.is_empty() {
        conditions.push(Condition {
            name: UNASSISTED.into(),
            assist: None,
            share: 1,
        });
    }
    if assignment == Assignment::Within && conditions.len() > seen.len() {
        return Err(err(
            fields.span(),
            "condition",
            &format!(
                "{} conditions within participants need at least as many fields ({} given): \
                 some condition would reach no participant",
                conditions.len(),
                seen.len()
            ),
        ));
    }
    let group_by = match raw.group_by {
        None => None,
        Some(g) => {
            let ok = survey.iter().any(|q| {
                &q.id == g.get_ref() && matches!(q.kind, QuestionKind::SingleChoice { .. })
            });
            if !ok {
                return Err(err(
                    g.span(),
                    "group_by",
                    &format!(
                        "{:?} is not a single-choice question of the survey",
                        g.get_ref()
                    ),
                ));
            }
            Some(g.into_inner())
        }
    };
    if let Some(c) = &raw.texts.consent
        && c.trim().is_empty()
    {
        return Err(FileError::key(
            file,
            "texts.consent",
            "must not be empty (leave the key out for no consent step)",
        ));
    }
    Ok(StudyFile {
        design: Design {
            title: raw.title.into_inner(),
            texts: raw.texts,
            survey,
            conditions,
            assignment,
            group_by,
        },
        scenario_folder: raw.scenarios.folder,
        fields: seen,
        practice: raw.scenarios.practice.unwrap_or(false),
        budget,
        max_waypoints,
        order: raw.order.unwrap_or_default(),
    })
}

/// The paper's study as a study file: what `tidepool study init` writes.
pub const STUDY_TEMPLATE: &str = r#"# A Tidepool study: `tidepool serve --study study.toml` runs it, and every key is checked
# before the server starts. The database keeps the file and its hash: a server started on
# that database with a changed file refuses, unless `--new-study-version` is given.

title = "Guiding a sampling robot"
budget = 190            # cells revealed per field
max_waypoints = 1000    # clicks per field (the paper's people had no limit but the budget)
order = "fixed"         # fixed, random or counterbalanced
# The report groups participants by this single-choice question of the survey.
group_by = "background"
# How participants get the conditions (below): within (each meets every condition, on
# different fields, counterbalanced) or between (each gets one, by the conditions' shares).
assignment = "within"

[texts]
# "markdown" (rendered to safe HTML; raw HTML is not passed) or "plain".
format = "markdown"
welcome = """
A small robot boat is out on a lake in which algae are growing. The amount of algae differs
from place to place: there are areas with a lot and areas with very little. Your job is to
guide the robot so that it collects samples from which **the best possible map of the whole
algae field** can be made.
"""
# Leave consent out for no consent step (the paper took consent on paper). With it, the
# start page shows it with a required checkbox, and nothing is stored before it is ticked.
consent = """
Taking part is voluntary. We store your participant code, your clicks and your answers to
the survey; no name is needed. You can withdraw at any time from the last page, or later
with your code and resume key, and your runs are then removed from the study's data.
"""
instructions = """
On the next screens you will see the lake as a grid of squares, all black at first: you do
not know yet how much algae is anywhere. The robot starts in the square marked in the
top-left corner.

- Each click (or tap) on a square sets the robot's **next waypoint**. The robot travels in a
  straight line from where it is to that square.
- Every square along that straight segment is sampled and **revealed**: it shows its colour,
  from dark purple (low algae content) to yellow (high algae content).
- The robot can record **190 samples** in each scenario. Squares that are already revealed
  do not count again. The counters show how many samples you have recorded and how many
  remain.
- When no samples are left, or whenever you are satisfied, press *Finish this scenario* to go
  on to the next one.

There are 12 scenarios, each with a different algae field. Take the time you need. At the
end we will ask you a few short questions about how you chose your waypoints.
"""
thanks = """
You have completed the study. Your answers have been saved. Please let the experimenter know
that you are done.
"""

[scenarios]
# A folder written by `tidepool scenarios` (relative to this file), and its fields in order.
folder = "study-scenarios"
fields = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]
practice = false

# The survey, in order. Kinds: strategies (the paper's checkboxes), free_text, short_text,
# single_choice (options), multiple_choice (options), number (min, max), likert (points, low, high).
[[survey]]
id = "strategy"
kind = "free_text"
prompt = "Describe your strategy when choosing waypoints, if you had one."

[[survey]]
id = "changed"
kind = "free_text"
prompt = "Did the data revealed along the path change the way you chose waypoints?"

[[survey]]
id = "strategies"
kind = "strategies"
prompt = "Which of these describe what you did?"

[[survey]]
id = "background"
kind = "single_choice"
prompt = "Which describes your background best?"
options = ["computer science or robotics", "oceanography or biology", "field-data processing", "other"]
required = true

[[survey]]
id = "years"
kind = "number"
prompt = "Years of experience in that field"
min = 0
max = 80

# Conditions: leave them out for one unassisted condition (the paper). An assisted condition
# shows the named planner's suggested next waypoint: a built-in planner, or your own as
# "exec:CMD" or "py:MODULE:CLASS" (docs/guide/own-planner.md; started for each suggestion,
# as the user who runs the server).
# [[condition]]
# name = "unassisted"
# [[condition]]
# name = "assisted_mi"
# assist = "mi"
# share = 1             # relative share of participants (between participants)
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_is_the_papers_study() {
        let s = parse_study_file("study.toml", STUDY_TEMPLATE).unwrap();
        assert_eq!(s.fields, (1..=12).collect::<Vec<_>>());
        assert_eq!(
            (s.budget, s.max_waypoints, s.order),
            (190, 1000, Order::Fixed)
        );
        assert_eq!(s.design.survey.len(), 5);
        assert_eq!(s.design.group_by.as_deref(), Some("background"));
        assert_eq!(s.design.conditions.len(), 1);
        assert_eq!(s.design.conditions[0].assist, None);
    }

    fn with(extra: &str, replace: (&str, &str)) -> Result<StudyFile, FileError> {
        let text = STUDY_TEMPLATE.replace(replace.0, replace.1) + extra;
        parse_study_file("study.toml", &text)
    }

    #[test]
    fn texts_render_to_html_without_raw_html_or_script_links() {
        let md = "**Hi** <script>alert(1)</script>\n\n[x](javascript:alert(1)) \
                  [ok](https://example.org/a?b) [rel](consent.html) ![i](data:text/html,x)";
        let html = render_text(TextFormat::Markdown, md);
        assert!(html.contains("<strong>Hi</strong>"), "{html}");
        assert!(!html.contains("<script"), "{html}");
        assert!(html.contains("&lt;script&gt;"), "{html}");
        assert!(!html.to_lowercase().contains("javascript:"), "{html}");
        assert!(!html.contains("data:text"), "{html}");
        assert!(html.contains("href=\"https://example.org/a?b\""), "{html}");
        assert!(html.contains("href=\"consent.html\""), "{html}");
        let plain = render_text(TextFormat::Plain, "a <b>\n\nc & d");
        assert_eq!(plain, "<p>a &lt;b&gt;</p>\n<p>c &amp; d</p>\n");
        let t = parse_study_file("s", STUDY_TEMPLATE).unwrap();
        assert!(
            render_text(t.design.texts.format, &t.design.texts.welcome)
                .contains("<strong>the best possible map")
        );
    }

    #[test]
    fn two_conditions_within_participants_parse() {
        let s = with(
            "\n[[condition]]\nname = \"unassisted\"\n[[condition]]\nname = \"assisted_mi\"\nassist = \"mi\"\n",
            ("", ""),
        )
        .unwrap();
        assert_eq!(s.design.conditions.len(), 2);
        let mi = tidepool_core::planner::PlannerKind::Mi;
        assert_eq!(s.design.conditions[1].assist, Some(mi.into()));
        assert_eq!(s.design.assignment, Assignment::Within);
    }

    #[test]
    fn each_malformed_study_file_gets_a_named_error_at_its_line() {
        let line_of_key =
            |text: &str, key: &str| text.lines().position(|l| l.starts_with(key)).unwrap() + 1;
        let t = STUDY_TEMPLATE;
        // (result, line (None: wherever the TOML parser points), key, words of the message)
        type Case<'a> = (
            Result<StudyFile, FileError>,
            Option<usize>,
            Option<&'a str>,
            &'a str,
        );
        let cases: Vec<Case> = vec![
            // unknown key
            (
                with("", ("budget = 190", "budget = 190\ncolour = 1")),
                Some(line_of_key(t, "budget") + 1),
                None,
                "colour",
            ),
            // wrong type
            (
                with("", ("budget = 190", "budget = \"many\"")),
                Some(line_of_key(t, "budget")),
                None,
                "invalid type",
            ),
            // empty scenario list
            (
                with(
                    "",
                    (
                        "fields = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]",
                        "fields = []",
                    ),
                ),
                Some(line_of_key(t, "fields")),
                Some("scenarios.fields"),
                "at least one field",
            ),
            // a planner that does not exist
            (
                with(
                    "\n[[condition]]\nname = \"a\"\nassist = \"oracle\"\n",
                    ("", ""),
                ),
                Some(t.lines().count() + 4),
                Some("condition.assist"),
                "oracle",
            ),
            // a condition no participant can get (between: share 0)
            (
                with(
                    "\n[[condition]]\nname = \"a\"\n[[condition]]\nname = \"b\"\nshare = 0\n",
                    ("assignment = \"within\"", "assignment = \"between\""),
                ),
                Some(t.lines().count() + 6),
                Some("condition.share"),
                "no participant",
            ),
            // ... or more conditions within participants than fields
            (
                with(
                    "\n[[condition]]\nname = \"a\"\n[[condition]]\nname = \"b\"\nassist = \"mi\"\n",
                    (
                        "fields = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]",
                        "fields = [3]",
                    ),
                ),
                Some(line_of_key(t, "fields")),
                Some("condition"),
                "reach no participant",
            ),
            // unknown key inside a survey question
            (
                with(
                    "",
                    (
                        "prompt = \"Years of experience in that field\"",
                        "prompt = \"Years\"\nunit = \"y\"",
                    ),
                ),
                None,
                None,
                "unit",
            ),
            // group_by naming something else
            (
                with("", ("group_by = \"background\"", "group_by = \"years\"")),
                Some(line_of_key(t, "group_by")),
                Some("group_by"),
                "single-choice",
            ),
        ];
        for (got, line, key, what) in cases {
            let e = got.unwrap_err();
            assert_eq!(e.file, "study.toml", "{e}");
            assert!(
                e.line.is_some() && line.is_none_or(|l| e.line == Some(l)),
                "want {line:?}: {e}"
            );
            assert_eq!(e.key.as_deref(), key, "{e}");
            assert!(e.message.contains(what), "want {what}: {e}");
            let at = match key {
                Some(k) => format!("study.toml:{}: {k}: ", e.line.unwrap()),
                None => format!("study.toml:{}: ", e.line.unwrap()),
            };
            assert_eq!(e.to_string(), format!("{at}{}", e.message));
        }
        // A mistake without one line names the file and key.
        let open = t.find("consent = \"\"\"").unwrap() + "consent = ".len();
        let close = open + 3 + t[open + 3..].find("\"\"\"").unwrap() + 3;
        let blank = format!("{}\" \"{}", &t[..open], &t[close..]);
        let e = parse_study_file("study.toml", &blank).unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (None, Some("texts.consent")),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "study.toml: texts.consent: must not be empty (leave the key out for no consent step)"
        );
    }
}
