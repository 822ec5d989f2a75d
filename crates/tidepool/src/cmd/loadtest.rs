//! `tidepool loadtest`: N simulated participants clicking as fast as they can against a
//! running `tidepool serve` on loopback; click latency percentiles, then a count of the
//! clicks in the study database (none lost, none doubled).

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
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

/// One request with `Connection: close`: status and body.
fn request(addr: SocketAddr, method: &str, path: &str, body: &str) -> Result<(u16, Value)> {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(5))
        .with_context(|| format!("connecting to {addr}"))?;
    s.set_read_timeout(Some(Duration::from_secs(30)))?;
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )?;
    let mut resp = String::new();
    s.read_to_string(&mut resp)?;
    let status = resp
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let text = resp.split_once("\r\n\r\n").map(|x| x.1).unwrap_or("");
    Ok((status, serde_json::from_str(text).unwrap_or(Value::Null)))
}

/// One simulated participant: the latencies of its clicks and how many it made.
fn participant(
    addr: SocketAddr,
    code: &str,
    scenarios: usize,
    seed: u64,
) -> Result<(Vec<f64>, usize)> {
    let mut rng = tidepool_core::rng::Rng::seed_from_u64(seed);
    let (st, mut state) = request(
        addr,
        "POST",
        "/api/participants",
        &format!(r#"{{"code":"{code}"}}"#),
    )?;
    if st != 200 {
        bail!("{code}: join answered {st}: {state}");
    }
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
            let (st, ans) = request(
                addr,
                "POST",
                &format!("/api/participants/{code}/clicks"),
                &body,
            )?;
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
            addr,
            "POST",
            &format!("/api/participants/{code}/finish"),
            &format!(r#"{{"scenario":{id}}}"#),
        )?;
        if st != 200 {
            bail!("{code}: finish answered {st}: {next}");
        }
        state = next;
        if state["stage"] != "scenario" {
            break;
        }
    }
    let n = lat.len();
    Ok((lat, n))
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
    let t0 = Instant::now();
    let handles: Vec<_> = (0..a.participants)
        .map(|i| {
            let code = format!("{tag}-{i:03}");
            let (addr, n, seed) = (
                a.addr,
                a.scenarios,
                a.seed.wrapping_mul(1000).wrapping_add(i as u64),
            );
            std::thread::spawn(move || participant(addr, &code, n, seed).map(|r| (code, r)))
        })
        .collect();
    let mut all = Vec::new();
    let mut made = Vec::new();
    for h in handles {
        let (code, (lat, n)) = h
            .join()
            .map_err(|_| anyhow::anyhow!("a participant thread panicked"))??;
        all.extend(lat);
        made.push((code, n));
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
