//! Per-seed means, for `reproduce --repeats`: how a finding varies from one study to the next.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::{Group, Scored, Subset, reconstructions, rmse_of};
use crate::evaluation::Reconstruction;
use crate::stats::{mean, sd as sample_sd};

/// Mean error of one group on one family in one seed's study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedRow {
    /// The study's master seed.
    pub seed: u64,
    /// Which reconstruction.
    pub reconstruction: Reconstruction,
    /// Group label.
    pub method: String,
    /// `GP` or `GMM`.
    pub family: Subset,
    /// Runs averaged.
    pub n: usize,
    /// Mean true RMSE.
    pub rmse: f64,
}

/// Per-seed means of every reconstruction, group and family, groups in table order.
pub fn per_seed(s: &Scored) -> Vec<SeedRow> {
    let mut acc: BTreeMap<(u64, Reconstruction, usize, Subset), Vec<f64>> = BTreeMap::new();
    let recs = reconstructions(s);
    for (i, r) in s.runs.iter().enumerate() {
        for &rec in &recs {
            if let Some(v) = rmse_of(r, rec) {
                acc.entry((r.seed, rec, s.style(&s.groups[i]), Subset::of(r.family)))
                    .or_default()
                    .push(v);
            }
        }
    }
    acc.into_iter()
        .filter_map(|((seed, reconstruction, g, family), v)| {
            Some(SeedRow {
                seed,
                reconstruction,
                method: s.order[g].label(),
                family,
                n: v.len(),
                rmse: mean(&v)?,
            })
        })
        .collect()
}

/// For each reconstruction and family: the mean and standard deviation over seeds of each
/// group's per-seed mean, and in how many seeds it is below random's.
pub fn per_seed_text(rows: &[SeedRow]) -> String {
    let mut out = String::new();
    let mut seeds: Vec<u64> = rows.iter().map(|r| r.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let _ = writeln!(
        out,
        "Over {} seeds: mean (sd) over seeds of each study's mean RMSE; 'below random' counts seeds",
        seeds.len()
    );
    let mut groups: Vec<(Reconstruction, Subset, &str)> = Vec::new();
    for r in rows {
        let k = (r.reconstruction, r.family, r.method.as_str());
        if !groups.contains(&k) {
            groups.push(k);
        }
    }
    groups.sort_by_key(|g| (g.0, g.1));
    let random = Group::from(tidepool_core::planner::PlannerKind::Random).label();
    for (rec, fam, m) in groups {
        let mine = |method: &str| -> Vec<&SeedRow> {
            rows.iter()
                .filter(|r| r.reconstruction == rec && r.family == fam && r.method == method)
                .collect()
        };
        let (ours, randoms) = (mine(m), mine(&random));
        let vals: Vec<f64> = ours.iter().map(|r| r.rmse).collect();
        let below = ours
            .iter()
            .filter(|r| randoms.iter().any(|x| x.seed == r.seed && r.rmse < x.rmse))
            .count();
        let (Some(mu), sd) = (mean(&vals), sample_sd(&vals)) else {
            continue;
        };
        let sd = sd.unwrap_or(0.0);
        let _ = writeln!(
            out,
            "{:<8} {fam:<4} {m:<16} {mu:.3} ({sd:.3})  below random in {below}/{} seeds",
            rec.key(),
            vals.len()
        );
    }
    out
}
