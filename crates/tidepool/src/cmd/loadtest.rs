//! `tidepool loadtest`: N simulated participants clicking against a running `tidepool serve`
//! on loopback over keep-alive connections (as browsers hold them), each from its own
//! loopback address (127.1.x.y), with its own session cookie and the page's Origin, so the
//! server's sessions, same-origin rule and per-address rate limits all apply as they do to
//! people; click latency percentiles, then a count of the clicks in the study database (none
//! lost, none doubled).

use std::collections::HashMap;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper::{Method, Request};
use hyper_util::client::legacy::connect::HttpConnector;
use hyper_util::rt::TokioExecutor;
use rand::{Rng as _, SeedableRng};
use serde_json::Value;
use tidepool_study::Store;

/// Samples from which a suggestion counts as late in a mission (the goal is stated at the
/// budget's end), for the report's late lines.
const LATE_SAMPLES: usize = 150;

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

/// One click as the load generator saw it.
#[derive(Debug, Clone, Copy)]
struct Click {
    /// Request to answer, ms.
    ms: f64,
    /// Samples revealed after it.
    samples: u64,
    /// True when the answer carried a suggestion (an assisted condition).
    suggested: bool,
}

type Client = hyper_util::client::legacy::Client<HttpConnector, Full<Bytes>>;

/// One request on a pooled keep-alive connection, as the page sends them (JSON, the study's
/// Origin, the session cookie): status, body and the session cookie it set, if any.
async fn request(
    client: &Client,
    addr: SocketAddr,
    method: Method,
    path: &str,
    body: String,
    cookie: Option<&str>,
) -> Result<(u16, Value, Option<String>)> {
    let mut req = Request::builder()
        .method(method)
        .uri(format!("http://{addr}{path}"))
        .header("content-type", "application/json")
        .header("origin", format!("http://{addr}"));
    if let Some(c) = cookie {
        req = req.header("cookie", c);
    }
    let req = req.body(Full::new(Bytes::from(body)))?;
    let resp = tokio::time::timeout(Duration::from_secs(30), client.request(req))
        .await
        .with_context(|| format!("{path}: no answer within 30 s"))?
        .with_context(|| format!("requesting {path} from {addr}"))?;
    let status = resp.status().as_u16();
    let set = resp
        .headers()
        .get("set-cookie")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .map(str::to_string);
    let bytes = resp.into_body().collect().await?.to_bytes();
    Ok((
        status,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
        set,
    ))
}

/// The loopback source address of participant `i`: 127.1.x.y, one per person.
fn source_address(i: usize) -> IpAddr {
    IpAddr::V4(Ipv4Addr::new(
        127,
        1 + (i >> 16) as u8,
        (i >> 8) as u8,
        i as u8,
    ))
}

/// One simulated participant: the latencies of its clicks, ms.
async fn participant(
    client: Client,
    addr: SocketAddr,
    code: String,
    scenarios: usize,
    seed: u64,
    click_rate: f64,
) -> Result<Vec<Click>> {
    let mut rng = tidepool_core::rng::Rng::seed_from_u64(seed);
    let (st, mut state, cookie) = request(
        &client,
        addr,
        Method::POST,
        "/api/participants",
        format!(r#"{{"code":"{code}","consent":true}}"#),
        None,
    )
    .await?;
    if st != 200 {
        bail!("{code}: join answered {st}: {state}");
    }
    let cookie = cookie.with_context(|| format!("{code}: the join set no session cookie"))?;
    let cookie = Some(cookie.as_str());
    // People do not click in step: each starts at a random moment of the first gap, and each
    // gap is drawn uniformly from 0.5..1.5 times the mean (a rate of `click_rate` per second).
    let gap = 1.0 / click_rate;
    let mut next_click = Instant::now() + Duration::from_secs_f64(rng.random_range(0.0..gap));
    let clicks_path = format!("/api/participants/{code}/clicks");
    let mut lat = Vec::new();
    for _ in 0..scenarios {
        let sc = &state["scenario"];
        let (id, cols, rows) = (
            sc["id"].as_u64().unwrap_or(0),
            sc["cols"].as_u64().unwrap_or(1),
            sc["rows"].as_u64().unwrap_or(1),
        );
        let mut seq = sc["next_seq"].as_u64().unwrap_or(1);
        let mut at = (sc["start"]["col"].as_u64(), sc["start"]["row"].as_u64());
        let cell = |v: &Value| Some((v["col"].as_u64()?, v["row"].as_u64()?));
        let mut suggestion = cell(&sc["suggestion"]);
        loop {
            let (c, r) = match suggestion.take() {
                Some(s) if rng.random_bool(0.5) => s,
                _ => (rng.random_range(0..cols), rng.random_range(0..rows)),
            };
            if (Some(c), Some(r)) == at {
                continue; // the page never sends a click on the robot's own square
            }
            tokio::time::sleep_until(next_click.into()).await;
            next_click = Instant::now().max(next_click)
                + Duration::from_secs_f64(gap * rng.random_range(0.5..1.5));
            let body = format!(r#"{{"scenario":{id},"seq":{seq},"col":{c},"row":{r}}}"#);
            let t = Instant::now();
            let (st, ans, _) =
                request(&client, addr, Method::POST, &clicks_path, body, cookie).await?;
            let ms = t.elapsed().as_secs_f64() * 1e3;
            if st != 200 {
                bail!("{code}: click {seq} answered {st}: {ans}");
            }
            suggestion = cell(&ans["suggestion"]);
            lat.push(Click {
                ms,
                samples: ans["samples"].as_u64().unwrap_or(0),
                suggested: suggestion.is_some(),
            });
            at = (
                ans["position"]["col"].as_u64(),
                ans["position"]["row"].as_u64(),
            );
            seq += 1;
            if ans["budget_left"].as_u64() == Some(0) {
                break;
            }
        }
        let (st, next, _) = request(
            &client,
            addr,
            Method::POST,
            &format!("/api/participants/{code}/finish"),
            format!(r#"{{"scenario":{id}}}"#),
            cookie,
        )
        .await?;
        if st != 200 {
            bail!("{code}: finish answered {st}: {next}");
        }
        state = next;
        if state["stage"] != "scenario" {
            break;
        }
    }
    Ok(lat)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() as f64 - 1.0) * p).round() as usize]
}

pub fn run(a: Args) -> Result<()> {
    if !a.addr.ip().is_loopback() || !a.addr.is_ipv4() {
        bail!(
            "--addr must be an IPv4 loopback address (the load generator never leaves this \
             machine, and gives each participant its own 127.1.x.y address)"
        );
    }
    if !(a.click_rate > 0.0 && a.click_rate.is_finite()) {
        bail!("--click-rate must be a positive number of clicks per second");
    }
    let tag = format!("load-{}-{}", a.seed, std::process::id());
    eprintln!(
        "loadtest: {} participants x {} scenarios against {}, {} clicks/s each on average",
        a.participants, a.scenarios, a.addr, a.click_rate
    );
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let t0 = Instant::now();
    let results = rt.block_on(async {
        let tasks: Vec<_> = (0..a.participants)
            .map(|i| {
                let mut connector = HttpConnector::new();
                connector.set_local_address(Some(source_address(i)));
                connector.set_nodelay(true);
                let client: Client =
                    hyper_util::client::legacy::Client::builder(TokioExecutor::new())
                        .pool_max_idle_per_host(2)
                        .build(connector);
                let code = format!("{tag}-{i:03}");
                let seed = a.seed.wrapping_mul(1000).wrapping_add(i as u64);
                let task = participant(
                    client,
                    a.addr,
                    code.clone(),
                    a.scenarios,
                    seed,
                    a.click_rate,
                );
                (code, tokio::spawn(task))
            })
            .collect();
        let mut out = Vec::new();
        for (code, t) in tasks {
            let lat = t.await.context("a participant task panicked")??;
            out.push((code, lat));
        }
        anyhow::Ok(out)
    })?;
    let mut clicks = Vec::new();
    let mut made = Vec::new();
    for (code, lat) in results {
        made.push((code, lat.len()));
        clicks.extend(lat);
    }
    let wall = t0.elapsed().as_secs_f64();
    let sorted = |keep: &dyn Fn(&Click) -> bool| {
        let mut v: Vec<f64> = clicks.iter().filter(|c| keep(c)).map(|c| c.ms).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let all = sorted(&|_| true);
    let store = Store::open(&a.db).with_context(|| format!("opening {}", a.db.display()))?;
    let rows = store.participants()?;
    let (mut lost, mut doubled) = (0usize, 0usize);
    let (mut planner_ms, mut planner_late_ms) = (Vec::new(), Vec::new());
    for (code, n) in &made {
        let p = rows
            .iter()
            .find(|p| &p.code == code)
            .with_context(|| format!("{code} is not in the database"))?;
        let stored = store.clicks(p.id)?;
        lost += n.saturating_sub(stored.len());
        doubled += stored.len().saturating_sub(*n);
        // The suggestion stored with a click was computed on the samples of the clicks
        // before it in its scenario (the store gives them by scenario, then in order).
        let mut seen: HashMap<usize, usize> = HashMap::new();
        for c in &stored {
            let samples = seen.entry(c.scenario).or_default();
            if let Some(s) = c.suggestion {
                let ms = s.compute_us as f64 / 1e3;
                planner_ms.push(ms);
                if *samples >= LATE_SAMPLES {
                    planner_late_ms.push(ms);
                }
            }
            *samples += c.revealed.len();
        }
    }
    planner_ms.sort_by(f64::total_cmp);
    planner_late_ms.sort_by(f64::total_cmp);
    println!(
        "clicks {} in {wall:.2} s ({:.0}/s); latency ms: median {:.2}, p90 {:.2}, p99 {:.2}, max {:.2}; \
         stored clicks: {lost} lost, {doubled} doubled",
        all.len(),
        all.len() as f64 / wall,
        percentile(&all, 0.5),
        percentile(&all, 0.9),
        percentile(&all, 0.99),
        all.last().copied().unwrap_or(0.0)
    );
    if a.assisted {
        let suggested = sorted(&|c| c.suggested);
        let late = sorted(&|c| c.suggested && c.samples >= LATE_SAMPLES as u64);
        if suggested.is_empty() || planner_ms.is_empty() {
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
                percentile(v, 0.5),
                percentile(v, 0.99),
                v[v.len() - 1]
            ),
        };
        println!("suggested clicks, latency ms: {}", line(&suggested));
        println!("  of them at >= {LATE_SAMPLES} samples: {}", line(&late));
        println!(
            "planner time per suggestion (stored by the server), ms: {}",
            line(&planner_ms)
        );
        println!(
            "  of them at >= {LATE_SAMPLES} samples: {}",
            line(&planner_late_ms)
        );
    }
    if lost + doubled > 0 {
        bail!("{lost} clicks lost and {doubled} doubled");
    }
    Ok(())
}
