//! A load generator for the study server: N simulated participants clicking against a
//! running server on loopback over keep-alive connections (as browsers hold them), each from
//! its own loopback address (127.1.x.y), with its own session cookie and the page's Origin,
//! so the server's sessions, same-origin rule and per-address rate limits all apply as they
//! do to people; then a count of the clicks in the study database (none lost, none doubled).

use std::collections::HashMap;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::Path;
use std::time::{Duration, Instant};

use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper::{Method, Request};
use hyper_util::client::legacy::connect::HttpConnector;
use hyper_util::rt::TokioExecutor;
use rand::{Rng as _, SeedableRng};
use serde_json::Value;

use crate::{Store, StudyError};

/// Samples from which a suggestion counts as late in a mission (the goal is stated at the
/// budget's end).
pub const LATE_SAMPLES: usize = 150;

/// How long a request may wait for its answer.
const ANSWER_WITHIN: Duration = Duration::from_secs(30);

/// What a load test does.
#[derive(Debug, Clone)]
pub struct LoadPlan {
    /// The server's address (IPv4 loopback).
    pub addr: SocketAddr,
    /// Concurrent simulated participants.
    pub participants: usize,
    /// Scenarios each plays (to the end of the budget, then finish).
    pub scenarios: usize,
    /// Seed of the simulated clicks.
    pub seed: u64,
    /// Mean clicks per second per participant, at random moments.
    pub click_rate: f64,
}

/// One click as the load generator saw it.
#[derive(Debug, Clone, Copy)]
pub struct Click {
    /// Request to answer, ms.
    pub ms: f64,
    /// Samples revealed after it.
    pub samples: u64,
    /// True when the answer carried a suggestion (an assisted condition).
    pub suggested: bool,
}

/// What a load test measured, and what the database holds afterwards.
#[derive(Debug, Clone)]
pub struct LoadResult {
    /// Every click, participant by participant.
    pub clicks: Vec<Click>,
    /// Wall time of the clicking, s.
    pub wall_s: f64,
    /// Clicks answered but not in the database.
    pub lost: usize,
    /// Clicks in the database more often than made.
    pub doubled: usize,
    /// Planner time of every stored suggestion, ms.
    pub planner_ms: Vec<f64>,
    /// Of those, the suggestions made at [`LATE_SAMPLES`] samples or more.
    pub planner_late_ms: Vec<f64>,
}

/// What can stop a load test.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The plan cannot run.
    #[error("{0}")]
    Plan(&'static str),
    /// A request the server refused.
    #[error("{code}: {what} answered {status}: {answer}")]
    Refused {
        /// The participant.
        code: String,
        /// Which request.
        what: String,
        /// The HTTP status.
        status: u16,
        /// The answer's body.
        answer: String,
    },
    /// A request that got no answer in time.
    #[error("{path}: no answer within 30 s")]
    Timeout {
        /// The request's path.
        path: String,
    },
    /// A request that failed on the way.
    #[error("requesting {path}: {message}")]
    Request {
        /// The request's path.
        path: String,
        /// What failed.
        message: String,
    },
    /// A join without a session cookie.
    #[error("{code}: the join set no session cookie")]
    NoCookie {
        /// The participant.
        code: String,
    },
    /// A participant the database does not have.
    #[error("{code} is not in the database")]
    NotStored {
        /// The participant.
        code: String,
    },
    /// The async runtime or a participant's task failed.
    #[error("{0}")]
    Runtime(String),
    /// Reading the database.
    #[error(transparent)]
    Study(#[from] StudyError),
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
) -> Result<(u16, Value, Option<String>), LoadError> {
    let mut req = Request::builder()
        .method(method)
        .uri(format!("http://{addr}{path}"))
        .header("content-type", "application/json")
        .header("origin", format!("http://{addr}"));
    if let Some(c) = cookie {
        req = req.header("cookie", c);
    }
    let req = req
        .body(Full::new(Bytes::from(body)))
        .map_err(|e| LoadError::Request {
            path: path.to_string(),
            message: e.to_string(),
        })?;
    let resp = tokio::time::timeout(ANSWER_WITHIN, client.request(req))
        .await
        .map_err(|_| LoadError::Timeout {
            path: path.to_string(),
        })?
        .map_err(|e| LoadError::Request {
            path: path.to_string(),
            message: format!("from {addr}: {e}"),
        })?;
    let status = resp.status().as_u16();
    let set = resp
        .headers()
        .get("set-cookie")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .map(str::to_string);
    let bytes = resp
        .into_body()
        .collect()
        .await
        .map_err(|e| LoadError::Request {
            path: path.to_string(),
            message: format!("reading the answer: {e}"),
        })?
        .to_bytes();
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

/// One simulated participant: its clicks as it saw them.
async fn participant(
    client: Client,
    addr: SocketAddr,
    code: String,
    scenarios: usize,
    seed: u64,
    click_rate: f64,
) -> Result<Vec<Click>, LoadError> {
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
    let refused = |what: String, status: u16, answer: &Value| LoadError::Refused {
        code: code.clone(),
        what,
        status,
        answer: answer.to_string(),
    };
    if st != 200 {
        return Err(refused("join".into(), st, &state));
    }
    let cookie = cookie.ok_or_else(|| LoadError::NoCookie { code: code.clone() })?;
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
                return Err(refused(format!("click {seq}"), st, &ans));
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
            return Err(refused("finish".into(), st, &next));
        }
        state = next;
        if state["stage"] != "scenario" {
            break;
        }
    }
    Ok(lat)
}

/// Runs `plan` against the server, then counts its clicks in the database at `db`.
pub fn run(plan: &LoadPlan, db: &Path) -> Result<LoadResult, LoadError> {
    if !plan.addr.ip().is_loopback() || !plan.addr.is_ipv4() {
        return Err(LoadError::Plan(
            "the address must be an IPv4 loopback address (the load generator never leaves \
             this machine, and gives each participant its own 127.1.x.y address)",
        ));
    }
    if !(plan.click_rate > 0.0 && plan.click_rate.is_finite()) {
        return Err(LoadError::Plan(
            "the click rate must be a positive number of clicks per second",
        ));
    }
    let tag = format!("load-{}-{}", plan.seed, std::process::id());
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| LoadError::Runtime(format!("starting the async runtime: {e}")))?;
    let t0 = Instant::now();
    let results = rt.block_on(async {
        let tasks: Vec<_> = (0..plan.participants)
            .map(|i| {
                let mut connector = HttpConnector::new();
                connector.set_local_address(Some(source_address(i)));
                connector.set_nodelay(true);
                let client: Client =
                    hyper_util::client::legacy::Client::builder(TokioExecutor::new())
                        .pool_max_idle_per_host(2)
                        .build(connector);
                let code = format!("{tag}-{i:03}");
                let seed = plan.seed.wrapping_mul(1000).wrapping_add(i as u64);
                let task = participant(
                    client,
                    plan.addr,
                    code.clone(),
                    plan.scenarios,
                    seed,
                    plan.click_rate,
                );
                (code, tokio::spawn(task))
            })
            .collect();
        let mut out = Vec::new();
        for (code, t) in tasks {
            let lat = t
                .await
                .map_err(|e| LoadError::Runtime(format!("participant {code}: {e}")))??;
            out.push((code, lat));
        }
        Ok::<_, LoadError>(out)
    })?;
    let wall_s = t0.elapsed().as_secs_f64();
    let store = Store::open(db)?;
    let rows = store.participants()?;
    let mut out = LoadResult {
        clicks: Vec::new(),
        wall_s,
        lost: 0,
        doubled: 0,
        planner_ms: Vec::new(),
        planner_late_ms: Vec::new(),
    };
    for (code, clicks) in results {
        let made = clicks.len();
        out.clicks.extend(clicks);
        let p = rows
            .iter()
            .find(|p| p.code == code)
            .ok_or_else(|| LoadError::NotStored { code: code.clone() })?;
        let stored = store.clicks(p.id)?;
        out.lost += made.saturating_sub(stored.len());
        out.doubled += stored.len().saturating_sub(made);
        // The suggestion stored with a click was computed on the samples of the clicks
        // before it in its scenario (the store gives them by scenario, then in order).
        let mut seen: HashMap<usize, usize> = HashMap::new();
        for c in &stored {
            let samples = seen.entry(c.scenario).or_default();
            if let Some(s) = c.suggestion {
                let ms = s.compute_us as f64 / 1e3;
                out.planner_ms.push(ms);
                if *samples >= LATE_SAMPLES {
                    out.planner_late_ms.push(ms);
                }
            }
            *samples += c.revealed.len();
        }
    }
    Ok(out)
}
