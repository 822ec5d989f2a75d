//! `tidepool serve`: the browser study on an embedded SQLite store.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use rand::Rng as _;
use tidepool_study::{AppState, Order, Store, StudyConfig, StudyScenario};

use super::common::{
    LoadedScenario, MixtureOpts, generate_scenarios, load_scenarios, write_scenarios,
};

/// Where a study keeps its data: shared by `serve` and `export`.
#[derive(clap::Args, Debug)]
pub struct StudyFiles {
    /// The study database (created and migrated on first start; WAL mode).
    #[arg(long, default_value = "study.sqlite")]
    pub db: PathBuf,
    /// Scenario folder the study runs with; created with the paper set (seed 1) when absent.
    #[arg(long, default_value = "study-scenarios")]
    pub scenarios: PathBuf,
}

/// How participants' scenario orders are chosen: shared by `serve` and `agents`, so that
/// agents meet the fields in the orders the server would give people.
#[derive(clap::Args, Debug)]
pub struct OrderArgs {
    /// Scenario order per participant: fixed (the paper), random or counterbalanced
    /// (Williams square rows by joining order).
    #[arg(long, default_value = "fixed")]
    pub order: String,
    /// Seed of the random orders (participant i's order is the same for the same seed).
    #[arg(long, default_value_t = 0)]
    pub order_seed: u64,
}

impl OrderArgs {
    /// Sets the order rule of `cfg`, or explains a bad name.
    pub fn apply(&self, cfg: &mut StudyConfig) -> Result<()> {
        cfg.order = match self.order.as_str() {
            "fixed" => Order::Fixed,
            "random" => Order::Random,
            "counterbalanced" => Order::Counterbalanced,
            other => bail!("--order: expected fixed, random or counterbalanced, got {other:?}"),
        };
        cfg.order_seed = self.order_seed;
        Ok(())
    }
}

/// Arguments of `tidepool serve`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    files: StudyFiles,
    /// Address to listen on (port 0: any free port).
    #[arg(long, default_value = "127.0.0.1:8080")]
    bind: String,
    /// Admin token for /admin; generated and printed once when not given.
    #[arg(long)]
    admin_token: Option<String>,
    #[command(flatten)]
    order: OrderArgs,
    /// Offer a practice scenario first (off by default, as in the paper).
    #[arg(long)]
    practice: bool,
}

/// The scenarios of a study folder, made with the paper's defaults when it does not exist.
pub fn study_scenarios(dir: &std::path::Path) -> Result<Vec<LoadedScenario>> {
    if !dir.exists() {
        let s = generate_scenarios(1, &MixtureOpts::default())?;
        write_scenarios(dir, &s, Some(1))?;
        eprintln!(
            "wrote the paper's scenario set (seed 1) to {}",
            dir.display()
        );
    }
    load_scenarios(dir)
}

/// The scenarios as the study crate wants them.
pub fn to_study(s: &[LoadedScenario]) -> Vec<StudyScenario> {
    s.iter()
        .map(|s| StudyScenario {
            id: s.id,
            field: s.field.clone(),
        })
        .collect()
}

pub fn run(a: Args) -> Result<()> {
    let scenarios = study_scenarios(&a.files.scenarios)?;
    let (token, generated) = match a.admin_token {
        Some(t) => (t, false),
        None => {
            let mut r = rand::rng();
            (
                (0..24)
                    .map(|_| format!("{:x}", r.random_range(0..16u8)))
                    .collect(),
                true,
            )
        }
    };
    let mut cfg = StudyConfig::new(to_study(&scenarios), token.clone());
    a.order.apply(&mut cfg)?;
    if a.practice {
        // A fresh field of the same kind as the study's first, never one of the twelve.
        let practice = generate_scenarios(0xBAD5EED, &MixtureOpts::default())?;
        cfg.practice = Some(practice[0].field.clone());
    }
    let db = &a.files.db;
    let store = Store::open(db).with_context(|| format!("opening {}", db.display()))?;
    let state = AppState::new(cfg, store)?;
    let rt = tokio::runtime::Runtime::new().context("starting the async runtime")?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(&a.bind)
            .await
            .with_context(|| format!("binding {}", a.bind))?;
        let addr = listener.local_addr()?;
        println!("listening on http://{addr}/");
        if generated {
            println!("admin: http://{addr}/admin?token={token}");
        }
        eprintln!(
            "database {}; scenarios {}; Ctrl-C stops",
            a.files.db.display(),
            a.files.scenarios.display()
        );
        tidepool_study::serve(listener, state).await?;
        Ok(())
    })
}
