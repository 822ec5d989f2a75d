//! HTTP-level tests of the study server, without a socket: `app(state).oneshot(request)`.
//! Every field value is unique across all scenarios (10000 s + 1000 + index + 0.5), so any
//! value of an unrevealed cell in any response body is found by scanning its numbers.

use std::collections::{HashMap, HashSet};

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tidepool_core::path::{Mission, MissionConfig};
use tidepool_core::{Cell, Field, Grid};
use tidepool_study::admin::encode_component;
use tidepool_study::{AppState, Store, StudyConfig, StudyScenario, app};
use tower::ServiceExt;

const TOKEN: &str = "admin-token-for-tests";

fn field(s: usize) -> Field {
    let g = Grid::paper();
    let values = (0..g.len())
        .map(|i| (10_000 * s + 1000 + i) as f64 + 0.5)
        .collect();
    Field::new(g, values).unwrap()
}

fn config(n: usize) -> StudyConfig {
    let scenarios = (1..=n)
        .map(|id| StudyScenario {
            id,
            field: field(id),
        })
        .collect();
    StudyConfig::new(scenarios, TOKEN)
}

/// The server under test plus the test's own view of what has been revealed.
struct Harness {
    app: Router,
    state: AppState,
    /// Value bits -> (scenario, cell), for every cell of every scenario.
    owner: HashMap<u64, (usize, Cell)>,
    revealed: HashSet<(usize, Cell)>,
    responses: usize,
}

impl Harness {
    fn new(cfg: StudyConfig) -> Harness {
        let mut owner = HashMap::new();
        let practice = cfg.practice.iter().map(|f| StudyScenario {
            id: 0,
            field: f.clone(),
        });
        for s in cfg.scenarios.iter().cloned().chain(practice) {
            for c in s.field.grid.cells() {
                owner.insert(s.field.at(c).to_bits(), (s.id, c));
            }
        }
        let state = AppState::new(cfg, Store::open_in_memory().unwrap()).unwrap();
        Harness {
            app: app(state.clone()),
            state,
            owner,
            revealed: HashSet::new(),
            responses: 0,
        }
    }

    async fn raw(&mut self, method: &str, uri: &str, body: Body) -> (StatusCode, String) {
        let req = Request::builder()
            .method(method)
            .uri(uri)
            .header("content-type", "application/json")
            .body(body)
            .unwrap();
        let resp = self.app.clone().oneshot(req).await.unwrap();
        let status = resp.status();
        let bytes = resp.into_body().collect().await.unwrap().to_bytes();
        let text = String::from_utf8(bytes.to_vec()).unwrap();
        self.check_leaks(uri, &text);
        (status, text)
    }

    async fn call(&mut self, method: &str, uri: &str, body: Option<Value>) -> (StatusCode, Value) {
        let body = body.map_or_else(Body::empty, |b| Body::from(b.to_string()));
        let (status, text) = self.raw(method, uri, body).await;
        let v = serde_json::from_str(&text).unwrap_or(Value::String(text));
        (status, v)
    }

    /// Fails on any number in `text` that is the value of a cell not yet revealed.
    fn check_leaks(&mut self, uri: &str, text: &str) {
        self.responses += 1;
        let numeric = |c: char| c.is_ascii_digit() || c == '.';
        for tok in text.split(|c: char| !numeric(c)).filter(|t| !t.is_empty()) {
            if let Ok(v) = tok.parse::<f64>()
                && let Some(&(s, cell)) = self.owner.get(&v.to_bits())
            {
                assert!(
                    self.revealed.contains(&(s, cell)),
                    "{uri} leaked the value {v} of unrevealed {cell} of scenario {s}"
                );
            }
        }
    }

    fn snapshot(&self) -> String {
        let store = self.state.store();
        let mut out = String::new();
        for p in store.participants().unwrap() {
            out += &format!(
                "{p:?}\n{:?}\n{:?}\n{:?}\n",
                store.clicks(p.id).unwrap(),
                store.finishes(p.id).unwrap(),
                store.survey(p.id).unwrap()
            );
        }
        out
    }

    /// Sends a request that must be refused with `status` and must change nothing.
    async fn refused(
        &mut self,
        method: &str,
        uri: &str,
        body: Body,
        status: StatusCode,
        says: &str,
    ) {
        let before = self.snapshot();
        let (got, text) = self.raw(method, uri, body).await;
        assert_eq!(got, status, "{method} {uri}: {text}");
        let v: Value = serde_json::from_str(&text).unwrap_or_else(|_| panic!("not JSON: {text}"));
        let msg = v["error"]
            .as_str()
            .unwrap_or_else(|| panic!("no error message: {text}"));
        assert!(msg.contains(says), "{method} {uri}: {msg:?} lacks {says:?}");
        assert_eq!(self.snapshot(), before, "{method} {uri} changed the store");
    }
}

fn clicks_uri(code: &str) -> String {
    format!("/api/participants/{}/clicks", encode_component(code))
}

fn click(scenario: usize, seq: usize, col: i64, row: i64) -> Value {
    json!({"scenario": scenario, "seq": seq, "col": col, "row": row})
}

fn json_body(v: Value) -> Body {
    Body::from(v.to_string())
}

/// The test's own mission mirrors the server's; the answer must match it exactly.
async fn click_ok(
    h: &mut Harness,
    m: &mut Mission,
    code: &str,
    scenario: usize,
    seq: usize,
    cell: Cell,
) -> Value {
    let expected = m.tell(cell).unwrap();
    for s in &expected.samples {
        h.revealed.insert((scenario, s.cell));
    }
    let body = click(scenario, seq, cell.col as i64, cell.row as i64);
    let (st, a) = h.call("POST", &clicks_uri(code), Some(body)).await;
    assert_eq!(st, StatusCode::OK, "{a}");
    let want: Vec<Value> = expected
        .samples
        .iter()
        .map(|s| json!({"col": s.cell.col, "row": s.cell.row, "value": s.value}))
        .collect();
    assert_eq!(a["revealed"], Value::Array(want));
    assert_eq!(a["seq"], seq);
    assert_eq!(a["samples"], m.samples().len());
    assert_eq!(a["budget_left"], m.budget_left());
    assert_eq!(a["position"], json!({"col": cell.col, "row": cell.row}));
    assert_eq!(a["done"], m.is_done());
    a
}

fn expected_scenario(id: usize, m: &Mission) -> Value {
    let samples: Vec<Value> = m
        .samples()
        .iter()
        .map(|s| json!({"col": s.cell.col, "row": s.cell.row, "value": s.value}))
        .collect();
    let waypoints: Vec<Value> = m
        .waypoints()
        .iter()
        .map(|c| json!({"col": c.col, "row": c.row}))
        .collect();
    json!({"id": id, "cols": 41, "rows": 21, "spacing_m": 10.0, "budget": 190,
           "start": {"col": 0, "row": 20}, "samples": samples, "waypoints": waypoints,
           "budget_left": m.budget_left(), "next_seq": m.waypoints().len() + 1, "done": m.is_done()})
}

fn mission(id: usize) -> Mission {
    let rules = MissionConfig {
        max_waypoints: 1000,
        ..MissionConfig::default()
    };
    Mission::new(field(id), rules).unwrap()
}

#[tokio::test]
async fn full_session_through_twelve_scenarios_never_leaks_a_value() {
    let mut h = Harness::new(config(12));
    for uri in ["/", "/assets/app.js", "/assets/style.css"] {
        let (st, _) = h.raw("GET", uri, Body::empty()).await;
        assert_eq!(st, StatusCode::OK, "{uri}");
    }
    let code = "P01";
    let (st, s) = h
        .call(
            "POST",
            "/api/participants",
            Some(json!({"code": code, "name": "Ann"})),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{s}");
    assert_eq!(s["stage"], "scenario");
    assert_eq!(s["count"], 12);
    assert_eq!(s["practice"], false);
    for id in 1..=12usize {
        let mut m = mission(id);
        let (_, s) = h
            .call("GET", &format!("/api/participants/{code}"), None)
            .await;
        assert_eq!(s["position"], id);
        assert_eq!(s["scenario"], expected_scenario(id, &m));
        let plan = [
            Cell::new(10, 20),
            Cell::new(10, 3 + id % 7),
            Cell::new(10, 20),
            Cell::new(25 + id, 0),
            Cell::new(40, 10),
        ];
        for (i, &c) in plan.iter().enumerate() {
            click_ok(&mut h, &mut m, code, id, i + 1, c).await;
        }
        if id == 3 {
            // Resume: joining again with the same code gives exactly the state before.
            let (_, before) = h
                .call("GET", &format!("/api/participants/{code}"), None)
                .await;
            let (st, again) = h
                .call("POST", "/api/participants", Some(json!({"code": code})))
                .await;
            assert_eq!(st, StatusCode::OK);
            assert_eq!(again, before);
            assert_eq!(before["scenario"], expected_scenario(3, &m));
            // A retried click gets the same answer and is applied once.
            let first = h
                .raw("POST", &clicks_uri(code), json_body(click(3, 2, 10, 6)))
                .await;
            assert_eq!(first.0, StatusCode::OK);
            let snap = h.snapshot();
            let retry = h
                .raw("POST", &clicks_uri(code), json_body(click(3, 2, 10, 6)))
                .await;
            assert_eq!(retry, first);
            assert_eq!(h.snapshot(), snap);
        }
        if id == 12 {
            // Spend the whole budget, then every further click is refused.
            let mut seq = plan.len();
            let mut row = 0;
            while !m.is_done() {
                seq += 1;
                row = (row + 7) % 21;
                let col = if seq.is_multiple_of(2) { 0 } else { 40 };
                click_ok(&mut h, &mut m, code, id, seq, Cell::new(col, row)).await;
            }
            assert_eq!(m.budget_left(), 0);
            let b = json_body(click(12, seq + 1, 5, 5));
            h.refused(
                "POST",
                &clicks_uri(code),
                b,
                StatusCode::CONFLICT,
                "no samples are left",
            )
            .await;
        }
        let (st, s) = h
            .call(
                "POST",
                &format!("/api/participants/{code}/finish"),
                Some(json!({"scenario": id})),
            )
            .await;
        assert_eq!(st, StatusCode::OK, "{s}");
        if id < 12 {
            assert_eq!(s["position"], id + 1);
            assert_eq!(s["scenario"]["id"], id + 1);
        } else {
            assert_eq!(s["stage"], "survey");
            assert_eq!(s["scenario"], Value::Null);
        }
    }
    let survey = json!({"strategy": "lines", "changed": "no", "strategies": ["coverage", "maxima"], "other": ""});
    let uri = format!("/api/participants/{code}/survey");
    let (st, s) = h.call("POST", &uri, Some(survey.clone())).await;
    assert_eq!(st, StatusCode::OK, "{s}");
    assert_eq!(s["stage"], "done");
    let (st, again) = h.call("POST", &uri, Some(survey)).await;
    assert_eq!(
        (st, &again),
        (StatusCode::OK, &s),
        "a retried survey is harmless"
    );
    // The admin may see everything; the leak check covers participant-facing answers only.
    let stored = h.state.store().clicks(1).unwrap();
    assert_eq!(stored.iter().filter(|c| c.scenario != 12).count(), 11 * 5);
    assert!(stored.iter().filter(|c| c.scenario == 12).count() > 5);
    assert!(h.responses > 80, "{} responses checked", h.responses);
}

#[tokio::test]
async fn every_refused_request_changes_nothing() {
    let mut h = Harness::new(config(3));
    let (st, _) = h
        .call("POST", "/api/participants", Some(json!({"code": "P02"})))
        .await;
    assert_eq!(st, StatusCode::OK);
    let mut m = mission(1);
    click_ok(&mut h, &mut m, "P02", 1, 1, Cell::new(0, 10)).await;
    click_ok(&mut h, &mut m, "P02", 1, 2, Cell::new(8, 10)).await;
    let u = clicks_uri("P02");
    let bad = StatusCode::BAD_REQUEST;
    let conflict = StatusCode::CONFLICT;
    let nf = StatusCode::NOT_FOUND;
    h.refused(
        "POST",
        &u,
        json_body(click(1, 3, 41, 0)),
        bad,
        "off the 41 x 21 grid",
    )
    .await;
    h.refused("POST", &u, json_body(click(1, 3, 0, 21)), bad, "off the")
        .await;
    h.refused("POST", &u, json_body(click(1, 3, -1, 0)), bad, "off the")
        .await;
    h.refused(
        "POST",
        &u,
        json_body(click(1, 5, 3, 3)),
        conflict,
        "next click of scenario 1 is 3",
    )
    .await;
    h.refused(
        "POST",
        &u,
        json_body(click(1, 0, 3, 3)),
        conflict,
        "out of order",
    )
    .await;
    h.refused(
        "POST",
        &u,
        json_body(click(1, 2, 3, 3)),
        conflict,
        "already made",
    )
    .await;
    h.refused(
        "POST",
        &u,
        json_body(click(2, 1, 3, 3)),
        conflict,
        "current scenario is 1",
    )
    .await;
    h.refused("POST", &u, json_body(click(99, 1, 3, 3)), nf, "not one of")
        .await;
    let other = clicks_uri("nobody");
    h.refused(
        "POST",
        &other,
        json_body(click(1, 1, 3, 3)),
        nf,
        "no participant",
    )
    .await;
    h.refused(
        "GET",
        "/api/participants/nobody",
        Body::empty(),
        nf,
        "no participant",
    )
    .await;
    h.refused(
        "POST",
        &u,
        Body::from("{\"scenario\": 1, "),
        bad,
        "malformed JSON",
    )
    .await;
    h.refused(
        "POST",
        &u,
        Body::from("{\"scenario\": 1}"),
        bad,
        "missing field",
    )
    .await;
    h.refused("POST", &u, Body::from(""), bad, "malformed JSON")
        .await;
    let fin = "/api/participants/P02/finish";
    h.refused(
        "POST",
        fin,
        json_body(json!({"scenario": 3})),
        conflict,
        "not open",
    )
    .await;
    let sv = "/api/participants/P02/survey";
    h.refused(
        "POST",
        sv,
        json_body(json!({"strategy": "x"})),
        conflict,
        "after the last",
    )
    .await;
    let wrong = json!({"strategies": ["luck"]});
    h.refused("POST", sv, json_body(wrong), bad, "unknown strategy")
        .await;
    let join = "/api/participants";
    let long = "x".repeat(65);
    h.refused(
        "POST",
        join,
        json_body(json!({"code": long})),
        bad,
        "at most 64",
    )
    .await;
    h.refused("POST", join, json_body(json!({"code": "  "})), bad, "empty")
        .await;
    h.refused(
        "POST",
        join,
        json_body(json!({"code": "a\nb"})),
        bad,
        "control",
    )
    .await;
    let huge = format!(
        "{{\"code\": \"P03\", \"name\": \"{}\"}}",
        "n".repeat(20_000)
    );
    h.refused(
        "POST",
        join,
        Body::from(huge),
        StatusCode::PAYLOAD_TOO_LARGE,
        "larger than 16384",
    )
    .await;
    let huge_click = format!(
        "{{\"scenario\": 1, \"seq\": 3, \"col\": 1, \"row\": 1, \"pad\": \"{}\"}}",
        " ".repeat(17_000)
    );
    h.refused(
        "POST",
        &u,
        Body::from(huge_click),
        StatusCode::PAYLOAD_TOO_LARGE,
        "larger than",
    )
    .await;
    // A finished scenario takes no more clicks; finishing it again is harmless.
    let (st, s) = h.call("POST", fin, Some(json!({"scenario": 1}))).await;
    assert_eq!((st, &s["scenario"]["id"]), (StatusCode::OK, &json!(2)));
    let (st, again) = h.call("POST", fin, Some(json!({"scenario": 1}))).await;
    assert_eq!((st, &again), (StatusCode::OK, &s));
    h.refused(
        "POST",
        &u,
        json_body(click(1, 3, 3, 3)),
        conflict,
        "already finished",
    )
    .await;
    // ... but a retry of a click made before the finish still gets its stored answer.
    let (st, a) = h.call("POST", &u, Some(click(1, 2, 8, 10))).await;
    assert_eq!((st, &a["seq"]), (StatusCode::OK, &json!(2)));
    h.refused("GET", "/api/nothing", Body::empty(), nf, "no such page")
        .await;
}

#[tokio::test]
async fn admin_needs_the_token() {
    let mut h = Harness::new(config(2));
    h.call("POST", "/api/participants", Some(json!({"code": "P1"})))
        .await;
    for base in [
        "/admin",
        "/api/admin/participants",
        "/api/admin/export",
        "/api/admin/export/clicks.csv",
        "/api/admin/export/survey.csv",
        "/admin/replay/P1/1",
    ] {
        for uri in [
            base.to_string(),
            format!("{base}?token=wrong"),
            format!("{base}?token="),
        ] {
            let (st, text) = h.raw("GET", &uri, Body::empty()).await;
            assert_eq!(st, StatusCode::UNAUTHORIZED, "{uri}");
            assert!(!text.contains("P1"), "{uri} told something: {text}");
        }
        let (st, _) = h
            .raw("GET", &format!("{base}?token={TOKEN}"), Body::empty())
            .await;
        assert_eq!(st, StatusCode::OK, "{base}");
        let req = Request::builder()
            .uri(base)
            .header("authorization", format!("Bearer {TOKEN}"))
            .body(Body::empty())
            .unwrap();
        assert_eq!(
            h.app.clone().oneshot(req).await.unwrap().status(),
            StatusCode::OK
        );
    }
}

#[tokio::test]
async fn sql_and_html_are_stored_inertly_and_shown_escaped() {
    let mut h = Harness::new(config(1));
    let code = "Robert'); DROP TABLE participants;--<script>alert(1)</script>";
    let name = "<img src=x onerror=alert(1)> & \"friends\"";
    let (st, s) = h
        .call(
            "POST",
            "/api/participants",
            Some(json!({"code": code, "name": name})),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{s}");
    assert_eq!(s["code"], code);
    let enc = encode_component(code);
    let mut m = mission(1);
    click_ok(&mut h, &mut m, code, 1, 1, Cell::new(4, 20)).await;
    let (st, _) = h
        .call(
            "POST",
            &format!("/api/participants/{enc}/finish"),
            Some(json!({"scenario": 1})),
        )
        .await;
    assert_eq!(st, StatusCode::OK);
    let text = "<b>bold</b>'; DELETE FROM clicks; --";
    let survey = json!({"strategy": text, "changed": "\"quoted\"", "strategies": ["other"], "other": "</td><script>x()</script>"});
    let (st, s) = h
        .call(
            "POST",
            &format!("/api/participants/{enc}/survey"),
            Some(survey),
        )
        .await;
    assert_eq!((st, &s["stage"]), (StatusCode::OK, &json!("done")));
    let store = h.state.store();
    let ps = store.participants().unwrap();
    assert_eq!(ps.len(), 1);
    assert_eq!(ps[0].code, code);
    assert_eq!(ps[0].name.as_deref(), Some(name));
    assert_eq!(store.clicks(ps[0].id).unwrap().len(), 1);
    let sv = store.survey(ps[0].id).unwrap().unwrap();
    assert_eq!(sv.strategy, text);
    assert_eq!(sv.other, "</td><script>x()</script>");
    for uri in [
        format!("/admin?token={TOKEN}"),
        format!("/admin/replay/{enc}/1?token={TOKEN}"),
    ] {
        let (st, page) = h.raw("GET", &uri, Body::empty()).await;
        assert_eq!(st, StatusCode::OK, "{uri}");
        assert!(!page.contains("<script>"), "{uri}: {page}");
        assert!(!page.contains("<img"), "{uri}: {page}");
        assert!(
            page.contains("&lt;script&gt;alert(1)&lt;/script&gt;"),
            "{uri}: {page}"
        );
    }
    let (_, csv) = h
        .raw(
            "GET",
            &format!("/api/admin/export/survey.csv?token={TOKEN}"),
            Body::empty(),
        )
        .await;
    let mut r = csv::Reader::from_reader(csv.as_bytes());
    let row = r.records().next().unwrap().unwrap();
    assert_eq!(&row[0], code);
    assert_eq!(&row[2], text);
}

#[tokio::test]
async fn practice_comes_first_and_counterbalanced_orders_are_recorded() {
    let mut cfg = config(4);
    cfg.practice = Some(field(9));
    cfg.order = tidepool_study::Order::Counterbalanced;
    let mut h = Harness::new(cfg);
    let (_, s) = h
        .call("POST", "/api/participants", Some(json!({"code": "A"})))
        .await;
    assert_eq!(
        (&s["practice"], &s["position"], &s["scenario"]["id"]),
        (&json!(true), &json!(0), &json!(0))
    );
    let rules = MissionConfig {
        max_waypoints: 1000,
        ..MissionConfig::default()
    };
    let mut m = Mission::new(field(9), rules).unwrap();
    click_ok(&mut h, &mut m, "A", 0, 1, Cell::new(3, 20)).await;
    let (_, s) = h
        .call(
            "POST",
            "/api/participants/A/finish",
            Some(json!({"scenario": 0})),
        )
        .await;
    assert_eq!(
        (&s["practice"], &s["position"], &s["scenario"]["id"]),
        (&json!(false), &json!(1), &json!(1))
    );
    let (_, s) = h
        .call("POST", "/api/participants", Some(json!({"code": "B"})))
        .await;
    assert_eq!(s["scenario"]["id"], 0);
    let orders: Vec<Vec<usize>> = h
        .state
        .store()
        .participants()
        .unwrap()
        .into_iter()
        .map(|p| p.order)
        .collect();
    assert_eq!(orders, vec![vec![1, 2, 4, 3], vec![2, 3, 1, 4]]);
}

async fn send(app: &Router, method: &str, uri: &str, body: Value) -> (StatusCode, Value) {
    let req = Request::builder()
        .method(method)
        .uri(uri)
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .unwrap();
    let resp = app.clone().oneshot(req).await.unwrap();
    let status = resp.status();
    let bytes = resp.into_body().collect().await.unwrap().to_bytes();
    (status, serde_json::from_slice(&bytes).unwrap())
}

/// Many participants at once share the writer's transactions (group commit), with refused
/// and retried clicks mixed into the same batches: every answer still equals the test's own
/// mission, a refused click leaves its batch-mates stored, and nothing is lost or doubled.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn concurrent_participants_with_refusals_in_the_same_batches() {
    use rand::{Rng as _, SeedableRng};
    let state = AppState::new(config(2), Store::open_in_memory().unwrap()).unwrap();
    let router = app(state.clone());
    let tasks: Vec<_> = (0..24)
        .map(|i| {
            let router = router.clone();
            tokio::spawn(async move {
                let code = format!("c{i:02}");
                let (st, s) =
                    send(&router, "POST", "/api/participants", json!({"code": code})).await;
                assert_eq!(st, StatusCode::OK, "{s}");
                let uri = clicks_uri(&code);
                let mut rng = tidepool_core::rng::Rng::seed_from_u64(i);
                let mut m = mission(1);
                let mut seq = 1;
                while m.budget_left() > 0 {
                    let cell = Cell::new(rng.random_range(0..41), rng.random_range(0..21));
                    // A refused click (off the grid, or out of order) just before the real one.
                    let bad = if seq % 2 == 0 {
                        click(1, seq, 41, 0)
                    } else {
                        click(1, seq + 1, 0, 0)
                    };
                    let (st, e) = send(&router, "POST", &uri, bad).await;
                    assert!(st.is_client_error(), "{code} seq {seq}: {st} {e}");
                    let expected = m.tell(cell).unwrap();
                    let body = click(1, seq, cell.col as i64, cell.row as i64);
                    let (st, a) = send(&router, "POST", &uri, body.clone()).await;
                    assert_eq!(st, StatusCode::OK, "{code} seq {seq}: {a}");
                    assert_eq!(
                        a["revealed"].as_array().unwrap().len(),
                        expected.samples.len()
                    );
                    assert_eq!(a["budget_left"], m.budget_left(), "{code} seq {seq}");
                    if seq % 5 == 0 {
                        // A retry of the same click is answered from the store, not applied again.
                        let (st, again) = send(&router, "POST", &uri, body).await;
                        assert_eq!(st, StatusCode::OK);
                        assert_eq!(again, a, "{code}: retried click {seq}");
                    }
                    seq += 1;
                }
                (code, m)
            })
        })
        .collect();
    for t in tasks {
        let (code, m) = t.await.unwrap();
        let (st, s) = send(
            &router,
            "GET",
            &format!("/api/participants/{code}"),
            Value::Null,
        )
        .await;
        assert_eq!(st, StatusCode::OK);
        assert_eq!(s["scenario"], expected_scenario(1, &m), "{code}");
        let p = state
            .store()
            .participants()
            .unwrap()
            .into_iter()
            .find(|p| p.code == code)
            .unwrap();
        assert_eq!(
            state.store().clicks(p.id).unwrap().len(),
            m.waypoints().len(),
            "{code}"
        );
    }
}
