//! The report's section on the study design: the conditions (Table 1 and Figs. 3-6 split
//! by condition, assisted against unassisted within participants, the participants against
//! the planner alone, and how suggestions were taken) and the groups of the grouping
//! question (per-group Table 1, per-field percentiles and the rank test).

use std::fmt::Write as _;
use std::path::Path;

use super::html::{self, esc, num, pval};
use super::page::{per_field_html, reconstruction_table, table1_html, with_ci};
use super::{ReportConfig, ReportError, Writer};
use crate::analysis::{self, AcceptanceBy, AcceptanceRow, Scored, Subset};
use crate::evaluation::Reconstruction;
use crate::figures;
use crate::progress::Observer;

/// Writes the design's tables and figures and returns the section's HTML (empty for a
/// study without conditions and without a grouping question).
pub(super) fn section(
    s: &Scored,
    cfg: &ReportConfig,
    w: &mut Writer<'_>,
    out: &Path,
    progress: &dyn Observer,
) -> Result<String, ReportError> {
    let mut b = String::new();
    if s.participants.iter().any(|p| !p.conditions.is_empty()) {
        b += &conditions(s, cfg, w, out, progress)?;
    }
    if let Some(q) = &cfg.group_by {
        b += &groups(s, q, cfg, w)?;
    }
    Ok(b)
}

fn conditions(
    s: &Scored,
    cfg: &ReportConfig,
    w: &mut Writer<'_>,
    out: &Path,
    progress: &dyn Observer,
) -> Result<String, ReportError> {
    progress.phase("condition figures", 6);
    let by = analysis::by_condition(s);
    let t1 = analysis::table1(&by, Some(&cfg.stats));
    let rows = analysis::conditions(&by, &t1);
    let pairs = analysis::condition_pairs(s, &cfg.stats);
    let per_field = analysis::per_field(&by, &cfg.stats);
    let ot_boxes = analysis::over_time(&by);
    let ot: Vec<_> = ot_boxes.iter().map(|(row, _)| row.clone()).collect();
    let accepted = analysis::acceptance(s);
    let alone = analysis::planner_alone(&by, &cfg.assists, &cfg.stats);
    w.table("conditions", &rows)?;
    w.table("condition_pairs", &pairs)?;
    w.table("table1_by_condition", &t1)?;
    w.table("per_field_by_condition", &per_field)?;
    w.table("over_time_by_condition", &ot)?;
    w.table("acceptance", &accepted)?;
    w.table("planner_alone", &alone)?;

    let mut b = String::from(
        "<h2>Conditions</h2><p>The participants' runs split by the condition they met on each \
         field (a study file's conditions). RMSE is the true RMSE; intervals are \
         percentile-bootstrap 95% intervals.</p>",
    );
    b += &reconstruction_table(
        "Runs by condition",
        &[
            "condition",
            "participants",
            "runs",
            "mean RMSE [95% CI]",
            "suggestions shown",
            "taken",
            "taken (%)",
        ],
        &rows,
        |r| r.reconstruction,
        |r| {
            vec![
                esc(&r.condition),
                r.participants.to_string(),
                r.runs.to_string(),
                with_ci(r.mean_rmse, r.ci_lo, r.ci_hi),
                r.suggested.to_string(),
                r.taken.to_string(),
                num(Some(100.0 * r.acceptance), 1),
            ]
        },
    );
    b += "<p>Within participants: each participant's mean RMSE in a condition minus their \
          mean in the baseline, over the participants who met both (negative: the condition \
          is better), with the Wilcoxon signed-rank test.</p>";
    b += &reconstruction_table(
        "Conditions compared within participants",
        &[
            "difference",
            "participants",
            "mean difference [95% CI]",
            "p",
            "note",
        ],
        &pairs,
        |r| r.reconstruction,
        |r| {
            vec![
                format!("{} \u{2212} {}", esc(&r.condition), esc(&r.baseline)),
                r.participants.to_string(),
                with_ci(r.mean_difference, r.ci_lo, r.ci_hi),
                pval(r.p_value),
                esc(r.note.as_deref().unwrap_or("")),
            ]
        },
    );
    b += &table1_html(&t1, "Table 1 by condition");
    let figs = [
        figures::per_field_boxes(
            &by,
            Reconstruction::V4Deg,
            out,
            "figures/fig3_per_field_v4_by_condition",
        )?,
        figures::per_field_boxes(
            &by,
            Reconstruction::Gp,
            out,
            "figures/fig4_per_field_gp_by_condition",
        )?,
        figures::over_time_boxes(
            &by,
            &ot_boxes,
            Subset::Gp,
            out,
            "figures/fig5_over_time_gp_fields_by_condition",
        )?,
        figures::over_time_boxes(
            &by,
            &ot_boxes,
            Subset::Gmm,
            out,
            "figures/fig6_over_time_gmm_fields_by_condition",
        )?,
    ];
    b += "<h3>Figures 3-6 by condition</h3>";
    for f in figs {
        progress.tick();
        b += &w.figure(f)?;
    }
    b += &per_field_html(&per_field, "Per field by condition", true);

    b += "<h3>The participants against the planner alone</h3>";
    if cfg.assists.is_empty() {
        b += "<p class=\"note\">Not computed: give the study file (<code>--study</code>) so \
              the report knows which planner assists in which condition.</p>";
    } else {
        b += "<p>Each condition's participants against each assisting planner's own robot \
              run on the same fields: runs with a lower RMSE than the planner's on that \
              field, and over fields the participants' mean minus the planner's RMSE \
              (negative: the participants are better) with the Wilcoxon signed-rank test.</p>";
        b += &reconstruction_table(
            "Participants against the planner alone",
            &[
                "condition",
                "planner alone",
                "fields",
                "runs better than the planner",
                "mean difference [95% CI]",
                "p",
                "note",
            ],
            &alone,
            |r| r.reconstruction,
            |r| {
                vec![
                    esc(&r.condition),
                    esc(r.planner.name()),
                    r.fields.to_string(),
                    format!("{} of {}", r.runs_better, r.runs),
                    with_ci(r.mean_difference, r.ci_lo, r.ci_hi),
                    pval(r.p_value),
                    esc(r.note.as_deref().unwrap_or("")),
                ]
            },
        );
    }

    b += "<h3>How suggestions were taken</h3>";
    if accepted.is_empty() {
        b += "<p>No suggestions were shown.</p>";
    } else {
        for by in [AcceptanceBy::Samples, AcceptanceBy::DistanceM] {
            progress.tick();
            let stem = match by {
                AcceptanceBy::Samples => "figures/acceptance_over_mission",
                AcceptanceBy::DistanceM => "figures/acceptance_by_distance",
            };
            b += &w.figure(figures::acceptance_figure(&accepted, by, out, stem)?)?;
            b += &acceptance_table(&accepted, by);
        }
    }
    Ok(b)
}

fn acceptance_table(rows: &[AcceptanceRow], by: AcceptanceBy) -> String {
    let (caption, bin) = match by {
        AcceptanceBy::Samples => ("Suggestions taken over the mission", "samples collected"),
        AcceptanceBy::DistanceM => ("Suggestions taken by distance", "distance (m)"),
    };
    let table: Vec<Vec<String>> = rows
        .iter()
        .filter(|r| r.by == by)
        .map(|r| {
            vec![
                esc(&r.condition),
                esc(&r.bin()),
                r.suggested.to_string(),
                r.taken.to_string(),
                num(Some(100.0 * r.acceptance), 1),
            ]
        })
        .collect();
    html::table(
        caption,
        &["condition", bin, "shown", "taken", "taken (%)"],
        &table,
    )
}

fn groups(
    s: &Scored,
    q: &str,
    cfg: &ReportConfig,
    w: &mut Writer<'_>,
) -> Result<String, ReportError> {
    let (rows, tests) = analysis::groups(s, q, &cfg.stats);
    let by = analysis::by_answer(s, q);
    let t1 = analysis::table1(&by, Some(&cfg.stats));
    let per_field = analysis::per_field(&by, &cfg.stats);
    w.table("groups", &rows)?;
    w.table("group_tests", &tests)?;
    w.table("table1_by_group", &t1)?;
    w.table("per_field_by_group", &per_field)?;
    let mut b = String::new();
    let _ = write!(
        b,
        "<h2>Groups by <code>{}</code></h2><p>Participants grouped by their answer to the \
         survey question <code>{}</code>. In the first table and the rank test each \
         participant counts once, by their mean RMSE over the fields they played (Mann-Whitney \
         U for two answered groups, Kruskal-Wallis H for more); Table 1 and the per-field \
         table below count runs.</p>",
        esc(q),
        esc(q)
    );
    b += &reconstruction_table(
        "Groups",
        &[
            "group",
            "participants",
            "mean of participant means [95% CI]",
        ],
        &rows,
        |r| r.reconstruction,
        |r| {
            vec![
                esc(&r.group),
                r.participants.to_string(),
                with_ci(r.mean_rmse, r.ci_lo, r.ci_hi),
            ]
        },
    );
    b += &reconstruction_table(
        "Rank test between the groups",
        &["groups", "test", "U or H", "p", "note"],
        &tests,
        |r| r.reconstruction,
        |r| {
            vec![
                r.groups.to_string(),
                esc(&r.test),
                num(Some(r.statistic), 3),
                pval(r.p_value),
                esc(r.note.as_deref().unwrap_or("")),
            ]
        },
    );
    b += &table1_html(&t1, "Table 1 by group");
    b += &per_field_html(&per_field, "Per field by group", true);
    Ok(b)
}
