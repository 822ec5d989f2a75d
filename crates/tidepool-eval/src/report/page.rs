//! The report page's text: Table 1 as HTML, the paper's findings in words, and the body
//! that puts tables and figures in the order of the paper's results section.

use std::fmt::Write as _;

use tidepool_core::record::RunKind;

use super::html::{self, esc, num, pval};
use super::{Provenance, ReportConfig};
use crate::analysis::{
    self, FieldRow, LearningRow, MeanRow, PairedRow, Scored, StrategyRow, Subset, population_label,
};
use crate::evaluation::Reconstruction;

/// An HTML table of `items` with a leading reconstruction column, then `headers` and `cells`;
/// V4 in metres left out (the page shows V4 in degrees and the GP).
pub(super) fn reconstruction_table<T>(
    caption: &str,
    headers: &[&str],
    items: &[T],
    reconstruction: impl Fn(&T) -> Reconstruction,
    cells: impl Fn(&T) -> Vec<String>,
) -> String {
    let mut all = vec!["reconstruction"];
    all.extend_from_slice(headers);
    html::table(caption, &all, &shown_rows(items, reconstruction, cells))
}

/// `mean [lo, hi]` with three decimals.
pub(super) fn with_ci(m: f64, lo: f64, hi: f64) -> String {
    format!(
        "{} [{}, {}]",
        num(Some(m), 3),
        num(Some(lo), 3),
        num(Some(hi), 3)
    )
}

/// The rows of a [`reconstruction_table`].
fn shown_rows<T>(
    items: &[T],
    reconstruction: impl Fn(&T) -> Reconstruction,
    cells: impl Fn(&T) -> Vec<String>,
) -> Vec<Vec<String>> {
    items
        .iter()
        .filter(|r| reconstruction(r) != Reconstruction::V4M)
        .map(|r| {
            let mut line = vec![reconstruction(r).to_string()];
            line.extend(cells(r));
            line
        })
        .collect()
}

/// Table 1 of `rows` as one HTML table per reconstruction.
pub(super) fn table1_html(rows: &[MeanRow], caption: &str) -> String {
    let mut out = String::new();
    let with_floor = rows.iter().any(|r| r.times_floor.is_some());
    for key in Reconstruction::ALL {
        let name = key.title();
        let mut body = Vec::new();
        let methods: Vec<&str> = {
            let mut m: Vec<&str> = Vec::new();
            for r in rows.iter().filter(|r| r.reconstruction == key) {
                if !m.contains(&r.method.as_str()) {
                    m.push(&r.method);
                }
            }
            m
        };
        for m in methods {
            let cell = |fam: Subset| {
                rows.iter()
                    .find(|r| r.reconstruction == key && r.method == m && r.family == fam)
            };
            let mut line = vec![esc(m)];
            for fam in Subset::ALL {
                line.push(match cell(fam) {
                    Some(r) => format!(
                        "{} [{}, {}] <small>n={}</small>",
                        num(Some(r.rmse), 3),
                        num(r.ci_lo, 3),
                        num(r.ci_hi, 3),
                        r.n
                    ),
                    None => "\u{2013}".into(),
                });
            }
            let all = cell(Subset::All);
            line.push(num(all.map(|r| r.paper_unit), 4));
            line.push(num(all.and_then(|r| r.paper), 3));
            if with_floor {
                for fam in Subset::ALL {
                    line.push(num(cell(fam).and_then(|r| r.times_floor), 2));
                }
            }
            body.push(line);
        }
        if body.is_empty() {
            continue;
        }
        let mut headers = vec![
            "method",
            "all fields: mean RMSE [95% CI]",
            "GP fields",
            "GMM fields",
            "paper's unit (all)",
            "paper (its unit)",
        ];
        if with_floor {
            headers.extend(["times the lattice floor (all)", "(GP)", "(GMM)"]);
        }
        out += &html::table(
            &format!("{caption}, {} reconstruction", esc(name)),
            &headers,
            &body,
        );
    }
    out
}

/// The per-field rows as one HTML table per reconstruction (V4 in degrees, GP): each
/// population's spread on the field and each robot's RMSE with its percentile among them;
/// a population column when `populations` (a split study) or when there are several.
pub(super) fn per_field_html(per_field: &[FieldRow], caption: &str, populations: bool) -> String {
    let mut b = String::new();
    let mut names: Vec<&str> = Vec::new();
    for r in per_field {
        if !names.contains(&r.population.as_str()) {
            names.push(&r.population);
        }
    }
    let several = populations || names.len() > 1;
    for key in [Reconstruction::V4Deg, Reconstruction::Gp] {
        let name = key.title();
        let mine: Vec<&FieldRow> = per_field
            .iter()
            .filter(|r| r.reconstruction == key)
            .collect();
        let mut robots: Vec<&str> = Vec::new();
        for r in &mine {
            if !robots.contains(&r.robot.as_str()) {
                robots.push(&r.robot);
            }
        }
        let mut fields: Vec<(&str, usize)> = Vec::new();
        for r in &mine {
            if !fields.contains(&(r.population.as_str(), r.field)) {
                fields.push((&r.population, r.field));
            }
        }
        let rows: Vec<Vec<String>> = fields
            .iter()
            .filter_map(|&(pop, f)| {
                let here = |r: &&&FieldRow| r.field == f && r.population == pop;
                let first = mine.iter().find(here)?;
                let mut line = Vec::new();
                if several {
                    line.push(esc(pop));
                }
                line.extend([
                    f.to_string(),
                    first.family.to_string(),
                    first.n.to_string(),
                    format!(
                        "{} [{}, {}]",
                        num(first.mean, 3),
                        num(first.mean_ci_lo, 3),
                        num(first.mean_ci_hi, 3)
                    ),
                    num(first.median, 3),
                    format!("{} \u{2013} {}", num(first.q1, 3), num(first.q3, 3)),
                    format!(
                        "{} ({})",
                        num(first.best_rmse, 3),
                        esc(first.best.as_deref().unwrap_or("-"))
                    ),
                ]);
                for robot in &robots {
                    line.push(match mine.iter().filter(here).find(|r| r.robot == *robot) {
                        Some(r) => format!(
                            "{} <small>({}%)</small>",
                            num(Some(r.robot_rmse), 3),
                            num(r.robot_percentile, 0)
                        ),
                        None => "\u{2013}".into(),
                    });
                }
                Some(line)
            })
            .collect();
        let mut headers: Vec<String> = Vec::new();
        if several {
            headers.push("participants".into());
        }
        headers.extend(
            [
                "field",
                "family",
                "n",
                "mean [95% CI]",
                "median",
                "quartiles",
                "best (who)",
            ]
            .iter()
            .map(|h| h.to_string()),
        );
        headers.extend(robots.iter().map(|r| format!("{r} (percentile)")));
        let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
        b += &html::table(
            &format!("{caption}, {} reconstruction", esc(name)),
            &headers,
            &rows,
        );
    }
    b
}

/// The paper's two findings, checked on this data (GP reconstruction).
pub(super) fn findings(
    s: &Scored,
    t1: &[MeanRow],
    per_field: &[FieldRow],
    paired: &[PairedRow],
) -> String {
    let who = population_label(s.population);
    let mean = |m: &str, fam: Subset| {
        t1.iter()
            .find(|r| r.reconstruction == Reconstruction::Gp && r.method == m && r.family == fam)
    };
    let mut items = Vec::new();
    let has_people = s.population == RunKind::Human;
    let robot = if s.robots().iter().any(|g| g.label() == "entropy") {
        Some("entropy".to_string())
    } else {
        analysis::best_robot(s).map(|g| g.label())
    };
    if let Some(robot) = &robot {
        let test = paired.iter().find(|r| {
            r.reconstruction == Reconstruction::Gp && r.robot == *robot && r.family == Subset::Gp
        });
        let pct: Vec<f64> = per_field
            .iter()
            .filter(|r| {
                r.reconstruction == Reconstruction::Gp
                    && r.robot == *robot
                    && r.family == Subset::Gp
            })
            .filter_map(|r| r.robot_percentile)
            .collect();
        let best: Vec<f64> = per_field
            .iter()
            .filter(|r| {
                r.reconstruction == Reconstruction::Gp
                    && r.robot == *robot
                    && r.family == Subset::Gp
            })
            .filter_map(|r| r.best_rmse)
            .collect();
        if let (Some(t), Some(r)) = (test, mean(robot, Subset::Gp)) {
            items.push(format!(
                "On the GP fields, robot {} has mean GP RMSE {}; the per-field means of the {who} \
                 are higher by {} on average [95% CI {}, {}] (Wilcoxon over {} fields: p = {}); \
                 the robot beats on average {}% of the {who} per field, and the best of them \
                 averages {} per field. The paper: GP+entropy beats the average human and is \
                 close to the best one.",
                esc(robot),
                num(Some(r.rmse), 3),
                num(Some(t.mean_difference), 3),
                num(Some(t.ci_lo), 3),
                num(Some(t.ci_hi), 3),
                t.fields,
                pval(t.p_value),
                num(crate::stats::mean(&pct), 0),
                num(crate::stats::mean(&best), 3),
            ));
        }
    }
    if let Some(random) = mean("random", Subset::Gmm) {
        let mut parts = Vec::new();
        for g in &s.order {
            let m = g.label();
            if m == "random" || (has_people && matches!(g, analysis::Group::Agent(_))) {
                continue;
            }
            if let Some(r) = mean(&m, Subset::Gmm) {
                parts.push(format!(
                    "{} {}",
                    esc(&m),
                    num(Some(r.rmse / random.rmse), 2)
                ));
            }
        }
        items.push(format!(
            "On the GMM fields, mean GP RMSE relative to random ({}): {}. The paper: on the \
             mixture fields every method, humans included, is near random.",
            num(Some(random.rmse), 3),
            parts.join(", ")
        ));
    }
    if items.is_empty() {
        return String::new();
    }
    let mut out = String::from("<h3>The paper's findings, checked here</h3><ul>");
    for i in items {
        let _ = write!(out, "<li>{i}</li>");
    }
    out + "</ul>"
}

#[allow(clippy::too_many_arguments)]
pub(super) fn page_body(
    s: &Scored,
    t1: &[MeanRow],
    per_field: &[FieldRow],
    paired: &[PairedRow],
    learning: &[LearningRow],
    strategies: &[StrategyRow],
    best: Option<&str>,
    best_robot: Option<&analysis::Group>,
    fig: &dyn Fn(&str) -> String,
    prov: &Provenance,
    cfg: &ReportConfig,
    design_html: &str,
    many_html: &str,
) -> String {
    let who = population_label(s.population);
    let count = |k: RunKind| s.participants.iter().filter(|p| p.kind == k).count();
    let (humans, agents) = (count(RunKind::Human), count(RunKind::Agent));
    let robots: Vec<String> = s.robots().iter().map(|g| g.label()).collect();
    let mut b = String::new();
    let _ = write!(
        b,
        "<p>{humans} human participant(s), {agents} scripted agent(s), robots: {}; {} field(s), \
         {} run(s) scored.</p>",
        esc(&robots.join(", ")),
        s.fields().len(),
        s.runs.len()
    );
    if s.population_runs().next().is_none() {
        b += "<p class=\"note\">No participant runs (neither people nor scripted agents): \
              the report shows the robots only.</p>";
    } else if s.population == RunKind::Agent {
        b += "<p class=\"note\">This study has no human participants yet: every participant \
              row, box and path below is a <b>scripted agent</b> (a rehearsal), not a person.</p>";
    }
    b += "<h2>Table 1: mean RMSE per method</h2><p>True RMSE (sqrt(SSE/N) over the 861 \
          cells) averaged over runs, with percentile-bootstrap 95% intervals over runs; the \
          paper's own unit, sqrt(SSE)/N, beside the paper's values. n is the number of runs.</p>";
    b += &table1_html(t1, "Table 1");
    b += &findings(s, t1, per_field, paired);
    b += "<h2>Figures 3 and 4: RMSE per field</h2>";
    b += &fig("fig3");
    b += &fig("fig4");
    let _ = write!(
        b,
        "<h2>Per field: the robots among the {who}</h2><p>Percentile: the share of the {who} \
         whose RMSE on the field is higher than the robot's (ties count half); best: the \
         lowest RMSE among the {who}.</p>"
    );
    b += &per_field_html(per_field, "Per field", false);
    let _ = write!(
        b,
        "<h2>Paired tests</h2><p>Wilcoxon signed-rank test over fields of the mean RMSE of the {who} \
         on each field against the robot's RMSE there (two-sided; exact null distribution \
         when there are no ties or zeros and n &le; 50, else the normal approximation). \
         Difference = {who} minus robot, so positive means the robot is better; its \
         interval is a bootstrap over fields.</p>"
    );
    b += &reconstruction_table(
        "Wilcoxon signed-rank tests",
        &[
            "robot",
            "fields",
            "n fields",
            "mean difference [95% CI]",
            "W+ / W-",
            "p",
            "method",
        ],
        paired,
        |r| r.reconstruction,
        |r| {
            vec![
                esc(&r.robot),
                r.family.to_string(),
                r.fields.to_string(),
                with_ci(r.mean_difference, r.ci_lo, r.ci_hi),
                format!("{} / {}", num(Some(r.w_plus), 1), num(Some(r.w_minus), 1)),
                pval(r.p_value),
                esc(r.note.as_deref().unwrap_or(&r.method)),
            ]
        },
    );
    b += "<h2>Figures 5 and 6: RMSE over time</h2>";
    b += &fig("fig5");
    b += &fig("fig6");
    let _ = write!(
        b,
        "<h2>Learning effect</h2><p>Does a participant's error fall over their 12 fields? Each \
         run's RMSE is divided by the mean of the {who} on that field (fields differ in difficulty) \
         and ranked against the field's position in that participant's order (Spearman).</p>"
    );
    let rows: Vec<Vec<String>> = learning
        .iter()
        .map(|r| {
            vec![
                r.reconstruction.to_string(),
                esc(&r.population),
                r.n.to_string(),
                num(Some(r.rho), 3),
                pval(r.p_value),
                esc(r.note.as_deref().unwrap_or("")),
            ]
        })
        .collect();
    b += &html::table(
        "Spearman rank correlation of position and relative error",
        &[
            "reconstruction",
            "participants",
            "n runs",
            "rho",
            "p",
            "note",
        ],
        &rows,
    );
    b += &fig("learning");
    b += "<h2>Table 2: strategies from the survey</h2>";
    let rows: Vec<Vec<String>> = strategies
        .iter()
        .map(|r| {
            vec![
                esc(if r.kind == "agent" {
                    "agents (scripted)"
                } else {
                    "humans"
                }),
                esc(&r.strategy),
                r.count.to_string(),
                r.respondents.to_string(),
            ]
        })
        .collect();
    if rows.is_empty() {
        b += "<p>No survey answers.</p>";
    } else {
        b += &html::table(
            "Strategies ticked",
            &["who", "strategy", "count", "respondents (n)"],
            &rows,
        );
    }
    b += design_html;
    b += "<h2>Paths</h2>";
    if let (Some(h), Some(r)) = (best, best_robot) {
        let _ = write!(
            b,
            "<p>The best of the {who} by mean GP RMSE over the fields they played: <b>{}</b>; \
             the best robot: <b>{}</b>.</p>",
            esc(h),
            esc(&r.label())
        );
    }
    b += &fig("best");
    b += &fig("paths");
    b += many_html;
    b += "<h2>How this report was made</h2><ul>";
    let _ = write!(b, "<li>tool: {}</li>", esc(&prov.tool));
    let _ = write!(
        b,
        "<li>command: <code>{}</code></li>",
        esc(&prov.command.join(" "))
    );
    for src in &prov.sources {
        let _ = write!(b, "<li>input: <code>{}</code></li>", esc(src));
    }
    let seeds: Vec<String> = prov.seeds.iter().map(u64::to_string).collect();
    let _ = write!(b, "<li>robot seeds: {}</li>", esc(&seeds.join(", ")));
    let _ = write!(
        b,
        "<li>evaluation: V4 in {:?}, GP tuning {}, over-time refits {}; bootstrap {} \
         resamples, level {}, seed {}</li>",
        cfg.eval.v4_coords,
        esc(&format!("{:?}", cfg.eval.gp.config.tuning)),
        cfg.eval.over_time,
        cfg.stats.resamples,
        cfg.stats.level,
        cfg.stats.seed
    );
    b += "<li>quartiles: linear interpolation between order statistics (numpy's default); \
          whiskers: the most extreme values within 1.5 IQR of the box.</li></ul>";
    b
}
