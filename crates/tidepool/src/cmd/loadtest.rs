//! `tidepool loadtest`: N simulated participants clicking as fast as they can against a
//! running `tidepool serve` on loopback over keep-alive connections (as browsers hold them);
//! click latency percentiles, then a count of the
//! clicks in the study database (none lost, none doubled).

use std::net::SocketAddr;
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
}

type Client = hyper_util::client::legacy::Client<HttpConnector, Full<Bytes>>;

/// One request on a pooled keep-alive connection, as a browser sends them: status and body.
async fn request(
    client: &Client,
    addr: SocketAddr,
    method: Method,
    path: &str,
    body: String,
) -> Result<(u16, Value)> {
    let req = Request::builder()
        .method(method)
        .uri(format!("http://{addr}{path}"))
        .header("content-type", "application/json")
        .body(Full::new(Bytes::from(body)))?;
    let resp = tokio::time::timeout(Duration::from_secs(30), client.request(req))
        .await
        .with_context(|| format!("{path}: no answer within 30 s"))?
        .with_context(|| format!("requesting {path} from {addr}"))?;
    let status = resp.status().as_u16();
    let bytes = resp.into_body().collect().await?.to_bytes();
    Ok((
        status,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    ))
}

/// One simulated participant: the latencies of its clicks, ms.
async fn participant(
    client: Client,
    addr: SocketAddr,
    code: String,
    scenarios: usize,
    seed: u64,
) -> Result<Vec<f64>> {
    let mut rng = tidepool_core::rng::Rng::seed_from_u64(seed);
    let (st, mut state) = request(
        &client,
        addr,
        Method::POST,
        "/api/participants",
        format!(r#"{{"code":"{code}"}}"#),
    )
    .await?;
    if st != 200 {
        bail!("{code}: join answered {st}: {state}");
    }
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
        loop {
            let (c, r) = (rng.random_range(0..cols), rng.random_range(0..rows));
            let body = format!(r#"{{"scenario":{id},"seq":{seq},"col":{c},"row":{r}}}"#);
            let t = Instant::now();
            let (st, ans) = request(&client, addr, Method::POST, &clicks_path, body).await?;
            lat.push(t.elapsed().as_secs_f64() * 1e3);
            if st != 200 {
                bail!("{code}: click {seq} answered {st}: {ans}");
            }
            seq += 1;
            if ans["budget_left"].as_u64() == Some(0) {
                break;
            }
        }
        let (st, next) = request(
            &client,
            addr,
            Method::POST,
            &format!("/api/participants/{code}/finish"),
            format!(r#"{{"scenario":{id}}}"#),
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
    if !a.addr.ip().is_loopback() {
        bail!("--addr must be a loopback address (the load generator never leaves this machine)");
    }
    let tag = format!("load-{}-{}", a.seed, std::process::id());
    eprintln!(
        "loadtest: {} participants x {} scenarios against {}",
        a.participants, a.scenarios, a.addr
    );
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let t0 = Instant::now();
    let results = rt.block_on(async {
        let client: Client = hyper_util::client::legacy::Client::builder(TokioExecutor::new())
            .pool_max_idle_per_host(a.participants)
            .build_http();
        let tasks: Vec<_> = (0..a.participants)
            .map(|i| {
                let code = format!("{tag}-{i:03}");
                let seed = a.seed.wrapping_mul(1000).wrapping_add(i as u64);
                let task = participant(client.clone(), a.addr, code.clone(), a.scenarios, seed);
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
    let mut all = Vec::new();
    let mut made = Vec::new();
    for (code, lat) in results {
        made.push((code, lat.len()));
        all.extend(lat);
    }
    let wall = t0.elapsed().as_secs_f64();
    all.sort_by(f64::total_cmp);
    let store = Store::open(&a.db).with_context(|| format!("opening {}", a.db.display()))?;
    let rows = store.participants()?;
    let (mut lost, mut doubled) = (0usize, 0usize);
    for (code, n) in &made {
        let p = rows
            .iter()
            .find(|p| &p.code == code)
            .with_context(|| format!("{code} is not in the database"))?;
        let stored = store.clicks(p.id)?.len();
        lost += n.saturating_sub(stored);
        doubled += stored.saturating_sub(*n);
    }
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
    if lost + doubled > 0 {
        bail!("{lost} clicks lost and {doubled} doubled");
    }
    Ok(())
}
