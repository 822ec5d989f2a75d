//! `tidepool loadtest`: N simulated participants clicking against a running `tidepool serve`
//! (`tidepool_study::loadtest`), then click latency percentiles and a count of the clicks in
//! the study database (none lost, none doubled).

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::{Result, bail};
use tidepool_eval::stats::quantile;
use tidepool_study::loadtest::{self, LATE_SAMPLES, LoadPlan};

/// Arguments of `tidepool loadtest`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The server's address (loopback only).
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: SocketAddr,
    /// The server's database, read afterwards to count the stored clicks.
    #[arg(long, default_value = "study.sqlite")]
    db: PathBuf,
    /// Concurrent simulated participants.
    #[arg(long, default_value_t = 100)]
    participants: usize,
    /// Scenarios each participant plays (to the end of the budget, then finish).
    #[arg(long, default_value_t = 2)]
    scenarios: usize,
    /// Seed of the simulated clicks.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Clicks per second each participant makes on average, at random moments (a quick
    /// person makes 2-5; the server's default per-address limit is 50 per second).
    #[arg(long, default_value_t = 20.0)]
    click_rate: f64,
    /// Against a study with an assisted condition (`serve --study`): participants take half
    /// the suggestions, and the report adds the latency of suggested clicks (by samples
    /// revealed) and the planner time the server stored (all, and at >= 150 samples); fails
    /// when no click was assisted.
    #[arg(long)]
    assisted: bool,
}

/// Quantile `p` of ascending `v` (numpy's linear rule), 0 when there is none.
fn q(v: &[f64], p: f64) -> f64 {
    quantile(v, p).unwrap_or(0.0)
}

fn sorted(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.collect();
    v.sort_by(f64::total_cmp);
    v
}

pub fn run(a: Args) -> Result<()> {
    let plan = LoadPlan {
        addr: a.addr,
        participants: a.participants,
        scenarios: a.scenarios,
        seed: a.seed,
        click_rate: a.click_rate,
    };
    eprintln!(
        "loadtest: {} participants x {} scenarios against {}, {} clicks/s each on average",
        a.participants, a.scenarios, a.addr, a.click_rate
    );
    let r = loadtest::run(&plan, &a.db)?;
    let all = sorted(r.clicks.iter().map(|c| c.ms));
    let (lost, doubled) = (r.lost, r.doubled);
    println!(
        "clicks {} in {:.2} s ({:.0}/s); latency ms: median {:.2}, p90 {:.2}, p99 {:.2}, max {:.2}; \
         stored clicks: {lost} lost, {doubled} doubled",
        all.len(),
        r.wall_s,
        all.len() as f64 / r.wall_s,
        q(&all, 0.5),
        q(&all, 0.9),
        q(&all, 0.99),
        all.last().copied().unwrap_or(0.0)
    );
    if a.assisted {
        let suggested = sorted(r.clicks.iter().filter(|c| c.suggested).map(|c| c.ms));
        let late = sorted(
            r.clicks
                .iter()
                .filter(|c| c.suggested && c.samples >= LATE_SAMPLES as u64)
                .map(|c| c.ms),
        );
        if suggested.is_empty() || r.planner_ms.is_empty() {
            bail!(
                "--assisted: no click was answered with a suggestion (is the server running a \
                 study file with an assisted condition?)"
            );
        }
        let line = |v: &[f64]| match v {
            [] => "none".to_string(),
            v => format!(
                "{} clicks, median {:.2}, p99 {:.2}, max {:.2}",
                v.len(),
                q(v, 0.5),
                q(v, 0.99),
                v[v.len() - 1]
            ),
        };
        let planner = sorted(r.planner_ms.iter().copied());
        let planner_late = sorted(r.planner_late_ms.iter().copied());
        println!("suggested clicks, latency ms: {}", line(&suggested));
        println!("  of them at >= {LATE_SAMPLES} samples: {}", line(&late));
        println!(
            "planner time per suggestion (stored by the server), ms: {}",
            line(&planner)
        );
        println!(
            "  of them at >= {LATE_SAMPLES} samples: {}",
            line(&planner_late)
        );
    }
    if lost + doubled > 0 {
        bail!("{lost} clicks lost and {doubled} doubled");
    }
    Ok(())
}
