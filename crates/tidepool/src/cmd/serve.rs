//! `tidepool serve`: the browser study on an embedded SQLite store.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use tidepool_study::source::{LoadedStudy, to_study};
use tidepool_study::{AppState, Limits, Order, Roster, ServeOptions, Store, StudyConfig};

use super::common::{GridOpts, LoadedScenario, MixtureOpts, generate_scenarios};

/// Where a study keeps its data: shared by `serve` and `export`.
#[derive(clap::Args, Debug)]
pub struct StudyFiles {
    /// The study database (created and migrated on first start; WAL mode).
    #[arg(long, default_value = "study.sqlite")]
    pub db: PathBuf,
    /// Scenario folder the study runs with; created with the paper set (seed 1) when absent.
    #[arg(long, default_value = "study-scenarios")]
    pub scenarios: PathBuf,
    /// The study file (`tidepool study init` writes the paper's): texts, fields, rules,
    /// survey and conditions. Its scenario folder replaces --scenarios.
    #[arg(long, conflicts_with = "scenarios")]
    pub study: Option<PathBuf>,
}

impl StudyFiles {
    /// The study file named by --study, if any (see [`LoadedStudy::read`]).
    pub fn load_study(&self) -> Result<Option<LoadedStudy>> {
        read_study(self.study.as_deref())
    }

    /// The scenarios the study runs on: the study file's, or the --scenarios folder's.
    pub fn scenarios(&self) -> Result<Vec<LoadedScenario>> {
        match self.load_study()? {
            Some(s) => Ok(s.scenarios),
            None => study_scenarios(&self.scenarios),
        }
    }
}

/// How participants' scenario orders are chosen: shared by `serve` and `agents`, so that
/// agents meet the fields in the orders the server would give people.
#[derive(clap::Args, Debug)]
pub struct OrderArgs {
    /// Scenario order per participant: fixed (the paper), random or counterbalanced
    /// (Williams square rows by joining order).
    #[arg(long, value_enum, default_value_t = Order::Fixed)]
    pub order: Order,
    /// Seed of the random orders (participant i's order is the same for the same seed).
    #[arg(long, default_value_t = 0)]
    pub order_seed: u64,
}

impl OrderArgs {
    /// Sets the order rule of `cfg`.
    pub fn apply(&self, cfg: &mut StudyConfig) {
        cfg.order = self.order;
        cfg.order_seed = self.order_seed;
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
    #[arg(long, conflicts_with = "study")]
    practice: bool,
    /// Start a new study version when the database was run with another study file (the
    /// export records each participant's version); without it such a start is refused.
    #[arg(long)]
    new_study_version: bool,
    /// Only the codes in this file (one a line, `#` comments) may join.
    #[arg(long)]
    roster: Option<PathBuf>,
    /// The address participants use, e.g. https://study.example.org: the origin that
    /// state-changing requests must come from, and `Secure` cookies when it is https.
    #[arg(long)]
    public_url: Option<String>,
    /// A host name participants reach this server by, besides its IP addresses, `localhost`
    /// and the --public-url (a lab machine's own name, e.g. `labpc.local`); repeatable.
    /// Requests for any other name are refused, against DNS rebinding.
    #[arg(long = "host", value_name = "NAME")]
    hosts: Vec<String>,
    /// Certificate chain (PEM) to serve HTTPS directly, with --tls-key.
    #[arg(long, requires = "tls_key")]
    tls_cert: Option<PathBuf>,
    /// Private key (PEM) of --tls-cert.
    #[arg(long, requires = "tls_cert")]
    tls_key: Option<PathBuf>,
    /// Behind a reverse proxy (Caddy, nginx) on this machine: take the client address from
    /// X-Forwarded-For and the scheme from X-Forwarded-Proto. Never without such a proxy.
    #[arg(long)]
    behind_proxy: bool,
    /// Where participants are sent after the survey (e.g. Prolific's completion link).
    #[arg(long)]
    completion_url: Option<String>,
    /// Most connections open at once.
    #[arg(long, default_value_t = 4096)]
    max_connections: usize,
    /// Most connections one address may hold at once (not applied with --behind-proxy, where
    /// every connection comes from the proxy: limit them there).
    #[arg(long, default_value_t = 256)]
    max_connections_per_address: usize,
    /// Joins one address may make at once, and then per minute.
    #[arg(long, default_value_t = 30)]
    joins_per_minute: u32,
    /// Participant requests (clicks) one address may make at once is 4x this; then per second.
    #[arg(long, default_value_t = 50)]
    requests_per_second: u32,
}

/// The study file at `path`, if given, showing what reading its scenarios noticed.
pub fn read_study(path: Option<&std::path::Path>) -> Result<Option<LoadedStudy>> {
    let study = path.map(LoadedStudy::read).transpose()?;
    for n in study.iter().flat_map(|s| &s.notes) {
        eprintln!("{n}");
    }
    Ok(study)
}

/// The scenarios of a study folder (the paper's set is written there when it does not
/// exist), showing what the reader noticed.
pub fn study_scenarios(dir: &std::path::Path) -> Result<Vec<LoadedScenario>> {
    let set = tidepool_study::source::study_scenarios(dir)?;
    set.notes.iter().for_each(|n| eprintln!("{n}"));
    Ok(set.scenarios)
}

pub fn run(a: Args) -> Result<()> {
    let study = a.files.load_study()?;
    if study.is_some() && (a.order.order != Order::Fixed || a.order.order_seed != 0) {
        bail!("--order and --order-seed come from the study file (its `order` key) with --study");
    }
    let generated = a.admin_token.is_none();
    let token = a
        .admin_token
        .unwrap_or_else(tidepool_study::config::generate_token);
    let (mut cfg, practice) = match &study {
        Some(s) => (s.config(token.clone()), s.file.practice),
        None => {
            let scenarios = study_scenarios(&a.files.scenarios)?;
            let mut cfg = StudyConfig::new(to_study(&scenarios), token.clone());
            a.order.apply(&mut cfg);
            (cfg, a.practice)
        }
    };
    cfg.new_study_version = a.new_study_version;
    if let Some(path) = &a.roster {
        let roster = Roster::read(path)?;
        eprintln!("roster {}: {} codes may join", path.display(), roster.len());
        cfg.access.roster = Some(roster);
    }
    cfg.access.public_url = a
        .public_url
        .as_deref()
        .map(|u| tidepool_study::config::check_url("--public-url", u, true))
        .transpose()?;
    for h in &a.hosts {
        cfg.access.add_host(h).context("--host")?;
    }
    if a.behind_proxy && cfg.access.public_url.is_none() {
        bail!(
            "--behind-proxy needs --public-url (the address participants use, e.g. \
             https://study.example.org): the proxy passes that host name on, and a server \
             answers only to names it knows"
        );
    }
    if let Some(u) = &a.completion_url {
        tidepool_study::config::check_url("--completion-url", u, false)?;
    }
    cfg.access.completion_url = a.completion_url.clone();
    cfg.access.behind_proxy = a.behind_proxy;
    cfg.limits = Limits::per_address(a.joins_per_minute, a.requests_per_second);
    let mut options = ServeOptions {
        max_connections: a.max_connections,
        max_per_address: (!a.behind_proxy).then_some(a.max_connections_per_address),
        ..ServeOptions::default()
    };
    if let (Some(cert), Some(key)) = (&a.tls_cert, &a.tls_key) {
        options.tls = Some(tidepool_study::tls_config(cert, key)?);
        cfg.access.tls = true;
    }
    if let Some((have, want)) = tidepool_study::net::raise_file_limit(a.max_connections) {
        eprintln!(
            "warning: the open-file limit is {have}; --max-connections {} needs about {want}",
            a.max_connections
        );
    }
    if practice {
        // A fresh field of the same kind as the study's first, never one of the twelve.
        let practice =
            generate_scenarios(0xBAD5EED, &MixtureOpts::default(), &GridOpts::default())?;
        cfg.practice = Some(practice[0].field.clone());
    }
    let db = &a.files.db;
    let store = Store::open(db).with_context(|| format!("opening {}", db.display()))?;
    let cfg_public = cfg.access.public_url.clone();
    let state = AppState::new(cfg, store).map_err(|e| match e {
        tidepool_study::StudyError::StudyChanged { version, .. } => anyhow::anyhow!(
            "{e}\nto start version {}, give --new-study-version; or give the old file with \
             --study, or another --db",
            version + 1
        ),
        e => e.into(),
    })?;
    let rt = tokio::runtime::Runtime::new().context("starting the async runtime")?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(&a.bind)
            .await
            .with_context(|| format!("binding {}", a.bind))?;
        let addr = listener.local_addr()?;
        let scheme = if options.tls.is_some() {
            "https"
        } else {
            "http"
        };
        println!("listening on {scheme}://{addr}/");
        let public = cfg_public.unwrap_or_else(|| format!("{scheme}://{addr}"));
        // A write error (a reader that closed the pipe after the first line) must not stop
        // the server, so these lines ignore it.
        let mut out = std::io::stdout();
        if generated {
            // The only copy of the token that is ever shown: it goes into the login form,
            // never into a URL.
            let _ = writeln!(
                out,
                "admin: {public}/admin (log in with the admin token {token})"
            );
        } else {
            let _ = writeln!(out, "admin: {public}/admin");
        }
        let _ = out.flush();
        eprintln!(
            "database {}; {}; Ctrl-C stops",
            a.files.db.display(),
            match &a.files.study {
                Some(s) => format!("study file {}", s.display()),
                None => format!("scenarios {}", a.files.scenarios.display()),
            }
        );
        tidepool_study::serve(listener, state, options).await?;
        Ok(())
    })
}
