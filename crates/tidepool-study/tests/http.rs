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
use tidepool_study::{AppState, Store, StudyConfig, StudyError, StudyScenario, app};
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
    let mut cfg = StudyConfig::new(scenarios, TOKEN);
    // The harness's requests name the server `study.test`, as a lab machine's own name would.
    cfg.access.hosts = vec![HOST.into()];
    cfg
}

/// The server under test plus the test's own view of what has been revealed.
struct Harness {
    app: Router,
    state: AppState,
    /// Value bits -> (scenario, cell), for every cell of every scenario.
    owner: HashMap<u64, (usize, Cell)>,
    revealed: HashSet<(usize, Cell)>,
    responses: usize,
    /// The cookies of the browser the harness currently plays (name -> value).
    cookies: HashMap<String, String>,
}

/// The host and origin the harness's requests come from.
const HOST: &str = "study.test";
const ORIGIN: &str = "http://study.test";

impl Harness {
    fn new(cfg: StudyConfig) -> Harness {
        let mut owner = HashMap::new();
        let practice = cfg.practice.iter().map(|f| StudyScenario {
            id: 0,
            field: f.clone(),
        });
        for s in cfg.scenarios.iter().cloned().chain(practice) {
            for c in s.field.grid().cells() {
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
            cookies: HashMap::new(),
        }
    }

    /// Plays a fresh browser from now on (no cookies); the old browser's cookies.
    fn new_browser(&mut self) -> HashMap<String, String> {
        std::mem::take(&mut self.cookies)
    }

    /// The `Cookie` header of the current browser.
    fn cookie_header(&self) -> String {
        let mut kv: Vec<String> = self
            .cookies
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        kv.sort();
        kv.join("; ")
    }

    /// A request as the study's own page sends it: JSON, same origin, the browser's cookies.
    async fn raw(&mut self, method: &str, uri: &str, body: Body) -> (StatusCode, String) {
        let req = Request::builder()
            .method(method)
            .uri(uri)
            .header("host", HOST)
            .header("origin", ORIGIN)
            .header("content-type", "application/json")
            .header("cookie", self.cookie_header())
            .body(body)
            .unwrap();
        self.send_request(uri, req).await
    }

    /// Sends `req` as it is (no headers added), keeps the cookies it sets, checks for leaks.
    async fn send_request(&mut self, uri: &str, req: Request<Body>) -> (StatusCode, String) {
        let resp = self.app.clone().oneshot(req).await.unwrap();
        for v in resp.headers().get_all("set-cookie") {
            let v = v.to_str().unwrap();
            let (kv, attrs) = v.split_once(';').unwrap_or((v, ""));
            let (k, val) = kv.split_once('=').unwrap();
            assert!(
                attrs.contains("HttpOnly") && attrs.contains("SameSite=Strict"),
                "{v}"
            );
            if val.is_empty() {
                self.cookies.remove(k);
            } else {
                self.cookies.insert(k.to_string(), val.to_string());
            }
        }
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
    // The harness's values (10000 s + 1000.5 to + 1860.5) leave the study's 0..20 scale: the
    // page gets the range widened to whole hundreds, never a cell's value.
    let lo = (10_000 * id + 1000) as f64;
    json!({"id": id, "cols": 41, "rows": 21, "spacing_m": 10.0, "budget": 190,
           "start": {"col": 0, "row": 20}, "samples": samples, "waypoints": waypoints,
           "budget_left": m.budget_left(), "next_seq": m.waypoints().len() + 1, "done": m.is_done(),
           "value_range": [lo, lo + 900.0]})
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
    let survey = json!({"answers": {"strategy": "lines", "changed": "no", "strategies": {"chosen": ["coverage", "maxima"], "other": ""}}});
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
    h.refused(
        "POST",
        &u,
        json_body(click(1, 3, 8, 10)),
        conflict,
        "already here",
    )
    .await;
    let forbidden = StatusCode::FORBIDDEN;
    let other = clicks_uri("nobody");
    h.refused(
        "POST",
        &other,
        json_body(click(1, 1, 3, 3)),
        forbidden,
        "no session",
    )
    .await;
    h.refused(
        "GET",
        "/api/participants/nobody",
        Body::empty(),
        forbidden,
        "no session",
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
        json_body(json!({"answers": {"strategy": "x"}})),
        conflict,
        "after the last",
    )
    .await;
    let wrong = json!({"answers": {"strategies": {"chosen": ["luck"]}}});
    h.refused("POST", sv, json_body(wrong), bad, "not one of its options")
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
    for (code, says) in [
        ("a\u{200B}b", "invisible"),
        ("a\u{202E}b", "invisible"),
        ("../x", "'/'"),
        ("=HYPERLINK(1)", "'='"),
    ] {
        h.refused("POST", join, json_body(json!({"code": code})), bad, says)
            .await;
    }
    for name in ["A\u{0}nn", "B\u{7}ob", "C\u{202E}arl"] {
        h.refused(
            "POST",
            join,
            json_body(json!({"code": "P09", "name": name})),
            bad,
            "the name contains",
        )
        .await;
    }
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

/// A GET with only the given headers (no cookies, no origin).
fn get_with(uri: &str, headers: &[(&str, &str)]) -> Request<Body> {
    let mut b = Request::builder().uri(uri).header("host", HOST);
    for (k, v) in headers {
        b = b.header(*k, *v);
    }
    b.body(Body::empty()).unwrap()
}

#[tokio::test]
async fn admin_needs_a_login_and_the_token_never_travels_in_a_url() {
    let mut h = Harness::new(config(2));
    h.call("POST", "/api/participants", Some(json!({"code": "P1"})))
        .await;
    let participant = h.new_browser();
    let bases = [
        "/admin",
        "/api/admin/participants",
        "/api/admin/export",
        "/api/admin/export/clicks.csv",
        "/api/admin/export/survey.csv",
        "/admin/replay/p1/1",
    ];
    for base in bases {
        let (st, text) = h.raw("GET", base, Body::empty()).await;
        assert_eq!(st, StatusCode::UNAUTHORIZED, "{base}");
        assert!(!text.contains("p1"), "{base} told something: {text}");
        for uri in [
            format!("{base}?token=wrong"),
            format!("{base}?token={TOKEN}"),
        ] {
            let (st, text) = h.raw("GET", &uri, Body::empty()).await;
            assert_eq!(
                st,
                StatusCode::BAD_REQUEST,
                "{uri}: a token in a URL is refused"
            );
            assert!(text.contains("not accepted in a URL"), "{uri}: {text}");
        }
        let req = get_with(base, &[("authorization", &format!("Bearer {TOKEN}"))]);
        let (st, _) = h.send_request(base, req).await;
        assert_eq!(st, StatusCode::OK, "{base} with Authorization: Bearer");
        let wrong = get_with(base, &[("authorization", "Bearer admin-token-for-testsX")]);
        assert_eq!(
            h.send_request(base, wrong).await.0,
            StatusCode::UNAUTHORIZED
        );
    }
    // The login form trades the token for an HttpOnly cookie.
    let (st, _) = h
        .call(
            "POST",
            "/api/admin/login",
            Some(json!({"token": "wrong-token-123"})),
        )
        .await;
    assert_eq!(st, StatusCode::UNAUTHORIZED);
    assert!(h.cookies.is_empty());
    let (st, _) = h
        .call("POST", "/api/admin/login", Some(json!({"token": TOKEN})))
        .await;
    assert_eq!(st, StatusCode::NO_CONTENT);
    assert!(h.cookies.contains_key("tidepool_admin"));
    for base in bases {
        let req = get_with(base, &[("cookie", &h.cookie_header())]);
        let resp = h.app.clone().oneshot(req).await.unwrap();
        assert_eq!(
            resp.status(),
            StatusCode::OK,
            "{base} with the admin cookie"
        );
        assert_eq!(resp.headers()["cache-control"], "no-store", "{base}");
        let body = resp.into_body().collect().await.unwrap().to_bytes();
        let text = String::from_utf8_lossy(&body);
        assert!(!text.contains(TOKEN), "{base} shows the token");
        assert!(!text.contains("token="), "{base} links with a token");
    }
    // A resume link for a participant who lost their key; the old key stops working.
    let (st, link) = h
        .call("POST", "/api/admin/participants/p1/resume", Some(json!({})))
        .await;
    assert_eq!(st, StatusCode::OK, "{link}");
    let key = link["resume_key"].as_str().unwrap().to_string();
    assert_eq!(
        link["link"],
        format!("http://{HOST}/#code=p1&resume={key}"),
        "a fragment: never sent to a server"
    );
    // ... and the participant's open sessions end with it (a squatter is out).
    let admin = std::mem::replace(&mut h.cookies, participant);
    let (st, _) = h.raw("GET", "/api/participants/p1", Body::empty()).await;
    assert_eq!(st, StatusCode::FORBIDDEN, "the old session was ended");
    h.cookies = admin;
    let (st, _) = h.call("POST", "/api/admin/logout", Some(json!({}))).await;
    assert_eq!(st, StatusCode::NO_CONTENT);
    assert!(!h.cookies.contains_key("tidepool_admin"));
    let (st, _) = h.raw("GET", "/api/admin/participants", Body::empty()).await;
    assert_eq!(st, StatusCode::UNAUTHORIZED, "logged out");
    // The participant, on a new device, resumes with the key from the link.
    let (st, s) = h
        .call(
            "POST",
            "/api/participants",
            Some(json!({"code": "P1", "resume_key": key})),
        )
        .await;
    assert_eq!((st, &s["code"]), (StatusCode::OK, &json!("p1")), "{s}");
}

#[tokio::test]
async fn sql_and_html_are_stored_inertly_and_shown_escaped() {
    let mut h = Harness::new(config(1));
    let code = "Robert.DROP-TABLE_participants";
    let name = "<script>alert(1)</script><img src=x onerror=alert(1)> & \"friends\"'); DROP TABLE participants;--";
    let (st, s) = h
        .call(
            "POST",
            "/api/participants",
            Some(json!({"code": code, "name": name})),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{s}");
    let code = "robert.drop-table_participants";
    assert_eq!(s["code"], code);
    let mut m = mission(1);
    click_ok(&mut h, &mut m, code, 1, 1, Cell::new(4, 20)).await;
    let (st, _) = h
        .call(
            "POST",
            &format!("/api/participants/{code}/finish"),
            Some(json!({"scenario": 1})),
        )
        .await;
    assert_eq!(st, StatusCode::OK);
    let text = "<b>bold</b>'; DELETE FROM clicks; --";
    let survey = json!({"answers": {"strategy": text, "changed": "=HYPERLINK(\"http://evil.test\",\"x\")", "strategies": {"chosen": ["other"], "other": "+SUM(1)</td><script>x()</script>"}}});
    let (st, s) = h
        .call(
            "POST",
            &format!("/api/participants/{code}/survey"),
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
    assert_eq!(sv.other, "+SUM(1)</td><script>x()</script>");
    let bearer = format!("Bearer {TOKEN}");
    for uri in ["/admin".to_string(), format!("/admin/replay/{code}/1")] {
        let (st, page) = h
            .send_request(&uri, get_with(&uri, &[("authorization", &bearer)]))
            .await;
        assert_eq!(st, StatusCode::OK, "{uri}");
        assert!(!page.contains("<script>alert"), "{uri}: {page}");
        assert!(!page.contains("<img"), "{uri}: {page}");
        assert!(
            !page.contains("<style>"),
            "{uri}: inline style breaks the CSP"
        );
    }
    let (_, page) = h
        .send_request("/admin", get_with("/admin", &[("authorization", &bearer)]))
        .await;
    assert!(
        page.contains("&lt;script&gt;alert(1)&lt;/script&gt;"),
        "{page}"
    );
    // Every CSV cell that would start a formula is neutralised; numbers stay numbers.
    let uri = "/api/admin/export/survey.csv";
    let (_, csv) = h
        .send_request(uri, get_with(uri, &[("authorization", &bearer)]))
        .await;
    let mut r = csv::Reader::from_reader(csv.as_bytes());
    let header = r.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let row = r.records().next().unwrap().unwrap();
    assert_eq!(&row[col("participant")], code);
    assert_eq!(&row[col("strategy")], text);
    assert_eq!(
        &row[col("changed")],
        "'=HYPERLINK(\"http://evil.test\",\"x\")"
    );
    assert_eq!(
        &row[col("strategies_other")],
        "'+SUM(1)</td><script>x()</script>"
    );
    assert!(
        row[col("t_ms")].parse::<i64>().is_ok(),
        "t_ms stays a number: {:?}",
        &row[col("t_ms")]
    );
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

/// One request as the page sends it from address 10.0.0.`who`, with `cookie`, which it
/// replaces when the answer sets one.
async fn send(
    app: &Router,
    who: u8,
    cookie: &mut String,
    method: &str,
    uri: &str,
    body: Value,
) -> (StatusCode, Value) {
    let req = Request::builder()
        .method(method)
        .uri(uri)
        .header("host", HOST)
        .header("origin", ORIGIN)
        .header("content-type", "application/json")
        .header("cookie", cookie.as_str())
        .extension(axum::extract::ConnectInfo(std::net::SocketAddr::from((
            [10, 0, 0, who],
            40_000,
        ))))
        .body(Body::from(body.to_string()))
        .unwrap();
    let resp = app.clone().oneshot(req).await.unwrap();
    if let Some(v) = resp.headers().get("set-cookie") {
        *cookie = v.to_str().unwrap().split(';').next().unwrap().to_string();
    }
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
                let mut cookie = String::new();
                let c = &mut cookie;
                let (st, s) = send(
                    &router,
                    i as u8,
                    c,
                    "POST",
                    "/api/participants",
                    json!({"code": code}),
                )
                .await;
                assert_eq!(st, StatusCode::OK, "{s}");
                let uri = clicks_uri(&code);
                let mut rng = tidepool_core::rng::Rng::seed_from_u64(i);
                let mut m = mission(1);
                let mut seq = 1;
                while m.budget_left() > 0 {
                    let cell = Cell::new(rng.random_range(0..41), rng.random_range(0..21));
                    if cell == m.position() {
                        continue;
                    }
                    // A refused click (off the grid, or out of order) just before the real one.
                    let bad = if seq % 2 == 0 {
                        click(1, seq, 41, 0)
                    } else {
                        click(1, seq + 1, 0, 0)
                    };
                    let (st, e) = send(&router, i as u8, c, "POST", &uri, bad).await;
                    assert!(st.is_client_error(), "{code} seq {seq}: {st} {e}");
                    let expected = m.tell(cell).unwrap();
                    let body = click(1, seq, cell.col as i64, cell.row as i64);
                    let (st, a) = send(&router, i as u8, c, "POST", &uri, body.clone()).await;
                    assert_eq!(st, StatusCode::OK, "{code} seq {seq}: {a}");
                    assert_eq!(
                        a["revealed"].as_array().unwrap().len(),
                        expected.samples.len()
                    );
                    assert_eq!(a["budget_left"], m.budget_left(), "{code} seq {seq}");
                    if seq % 5 == 0 {
                        // A retry of the same click is answered from the store, not applied again.
                        let (st, again) = send(&router, i as u8, c, "POST", &uri, body).await;
                        assert_eq!(st, StatusCode::OK);
                        assert_eq!(again, a, "{code}: retried click {seq}");
                    }
                    seq += 1;
                }
                (code, m, cookie)
            })
        })
        .collect();
    for t in tasks {
        let (code, m, mut cookie) = t.await.unwrap();
        let (st, s) = send(
            &router,
            0,
            &mut cookie,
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

/// A second browser that knows (or guesses) a participant's code reads nothing and changes
/// nothing; its refusals are the same whether or not the code exists; the resume key, and
/// only the resume key, lets it continue.
#[tokio::test]
async fn a_second_browser_that_knows_the_code_can_neither_read_nor_act() {
    let mut h = Harness::new(config(2));
    let (st, s) = h
        .call(
            "POST",
            "/api/participants",
            Some(json!({"code": "P01", "name": "Ann"})),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{s}");
    let key = s["resume_key"]
        .as_str()
        .expect("a new participant gets a resume key")
        .to_string();
    assert!(h.cookies.contains_key("tidepool_session"));
    let mut m = mission(1);
    click_ok(&mut h, &mut m, "p01", 1, 1, Cell::new(0, 10)).await;
    let owner = h.new_browser();
    let forbidden = StatusCode::FORBIDDEN;
    for code in ["p01", "P01", "nobody"] {
        let enc = encode_component(code);
        let gets = h
            .raw("GET", &format!("/api/participants/{enc}"), Body::empty())
            .await;
        assert_eq!(gets.0, forbidden, "{code}");
        let v: Value = serde_json::from_str(&gets.1).unwrap();
        assert_eq!(v["need"], "resume_key");
        assert!(
            v.get("scenario").is_none() && v.get("stage").is_none(),
            "{v}"
        );
        if code != "p01" {
            // A known and an unknown code are refused with the very same answer.
            let known = h.raw("GET", "/api/participants/p01", Body::empty()).await;
            assert_eq!(known, gets, "probing {code}");
        }
        h.refused(
            "POST",
            &clicks_uri(code),
            json_body(click(1, 2, 5, 5)),
            forbidden,
            "no session",
        )
        .await;
        h.refused(
            "POST",
            &format!("/api/participants/{enc}/finish"),
            json_body(json!({"scenario": 1})),
            forbidden,
            "no session",
        )
        .await;
        h.refused(
            "POST",
            &format!("/api/participants/{enc}/survey"),
            json_body(json!({"answers": {"strategy": "x"}})),
            forbidden,
            "no session",
        )
        .await;
    }
    // Joining with the same code: refused, the key is asked for, nothing of the session shown.
    for code in ["P01", " p01 ", "p01"] {
        h.refused(
            "POST",
            "/api/participants",
            json_body(json!({"code": code})),
            forbidden,
            "already in use",
        )
        .await;
    }
    h.refused(
        "POST",
        "/api/participants",
        json_body(json!({"code": "p01", "resume_key": "AAAA-AAAA-AAAA-AAAA"})),
        forbidden,
        "does not match",
    )
    .await;
    assert!(h.cookies.is_empty(), "no session for a refused browser");
    // A stolen session cookie of another participant does not open this one.
    let (st, _) = h
        .call("POST", "/api/participants", Some(json!({"code": "P02"})))
        .await;
    assert_eq!(st, StatusCode::OK);
    h.refused(
        "POST",
        &clicks_uri("p01"),
        json_body(click(1, 2, 5, 5)),
        forbidden,
        "no session",
    )
    .await;
    h.new_browser();
    // With the key (typed in lower case, with spaces), the second browser continues.
    let typed = key.to_lowercase().replace('-', " ");
    let (st, s) = h
        .call(
            "POST",
            "/api/participants",
            Some(json!({"code": "p01", "resume_key": typed})),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{s}");
    assert_eq!(s["resume_key"], key);
    assert_eq!(s["scenario"], expected_scenario(1, &m));
    click_ok(&mut h, &mut m, "p01", 1, 2, Cell::new(9, 10)).await;
    // ... and the first browser keeps its own session.
    h.cookies = owner;
    let (st, s) = h.call("GET", "/api/participants/p01", None).await;
    assert_eq!(
        (st, &s["scenario"]),
        (StatusCode::OK, &expected_scenario(1, &m))
    );
}

/// What another site's page can send without a preflight (a `text/plain` or form body, with
/// its own Origin or none) changes nothing.
#[tokio::test]
async fn cross_origin_and_non_json_posts_change_nothing() {
    let mut h = Harness::new(config(3));
    let (st, _) = h
        .call("POST", "/api/participants", Some(json!({"code": "P01"})))
        .await;
    assert_eq!(st, StatusCode::OK);
    let cookie = h.cookie_header();
    let finish = json!({"scenario": 1}).to_string();
    let attacks: [(&str, Option<&str>, StatusCode); 6] = [
        (
            "text/plain",
            Some(ORIGIN),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
        ),
        (
            "application/x-www-form-urlencoded",
            Some(ORIGIN),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
        ),
        (
            "multipart/form-data; boundary=x",
            Some(ORIGIN),
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
        ),
        (
            "application/json",
            Some("http://evil.test"),
            StatusCode::FORBIDDEN,
        ),
        ("application/json", Some("null"), StatusCode::FORBIDDEN),
        ("application/json", None, StatusCode::FORBIDDEN),
    ];
    for (ct, origin, want) in attacks {
        for uri in [
            "/api/participants/p01/finish",
            "/api/participants/p01/withdraw",
            "/api/participants",
            "/api/admin/login",
        ] {
            let mut b = Request::builder()
                .method("POST")
                .uri(uri)
                .header("host", HOST)
                .header("content-type", ct)
                .header("cookie", &cookie);
            if let Some(o) = origin {
                b = b.header("origin", o);
            }
            let before = h.snapshot();
            let (st, text) = h
                .send_request(uri, b.body(Body::from(finish.clone())).unwrap())
                .await;
            assert_eq!(st, want, "{uri} {ct} {origin:?}: {text}");
            assert_eq!(
                h.snapshot(),
                before,
                "{uri} {ct} {origin:?} changed the store"
            );
        }
    }
    let (_, s) = h.call("GET", "/api/participants/p01", None).await;
    assert_eq!(s["position"], 1, "still on scenario 1");
}

#[tokio::test]
async fn a_roster_admits_only_listed_codes() {
    let mut cfg = config(1);
    cfg.access.roster = Some(tidepool_study::Roster::parse("roster.txt", "P01\nP02\n").unwrap());
    let mut h = Harness::new(cfg);
    h.refused(
        "POST",
        "/api/participants",
        json_body(json!({"code": "P03"})),
        StatusCode::FORBIDDEN,
        "not on the study's list",
    )
    .await;
    let (st, s) = h
        .call("POST", "/api/participants", Some(json!({"code": " p02"})))
        .await;
    assert_eq!((st, &s["code"]), (StatusCode::OK, &json!("p02")));
}

/// `Case` and `case` are one participant: the second is asked for the first's resume key
/// instead of silently starting a new session.
#[tokio::test]
async fn case_variants_of_a_code_are_one_participant() {
    let mut h = Harness::new(config(1));
    let (st, s) = h
        .call("POST", "/api/participants", Some(json!({"code": "Case"})))
        .await;
    assert_eq!((st, &s["code"]), (StatusCode::OK, &json!("case")));
    h.new_browser();
    h.refused(
        "POST",
        "/api/participants",
        json_body(json!({"code": "CASE"})),
        StatusCode::FORBIDDEN,
        "already in use",
    )
    .await;
    let (st, _) = h
        .call(
            "POST",
            "/api/participants",
            Some(json!({"code": "case-p3"})),
        )
        .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(h.state.store().participants().unwrap().len(), 2);
}

#[tokio::test]
async fn joins_and_clicks_are_rate_limited_per_address() {
    let mut cfg = config(1);
    cfg.limits.join_burst = 3;
    cfg.limits.request_burst = 5;
    cfg.limits.requests_per_second = 1;
    let mut h = Harness::new(cfg);
    for i in 0..3 {
        h.new_browser();
        let (st, _) = h
            .call(
                "POST",
                "/api/participants",
                Some(json!({"code": format!("p{i}")})),
            )
            .await;
        assert_eq!(st, StatusCode::OK);
    }
    let req = Request::builder()
        .method("POST")
        .uri("/api/participants")
        .header("host", HOST)
        .header("origin", ORIGIN)
        .header("content-type", "application/json")
        .body(Body::from(json!({"code": "p9"}).to_string()))
        .unwrap();
    let resp = h.app.clone().oneshot(req).await.unwrap();
    assert_eq!(resp.status(), StatusCode::TOO_MANY_REQUESTS);
    assert!(
        resp.headers()["retry-after"]
            .to_str()
            .unwrap()
            .parse::<u64>()
            .unwrap()
            >= 1
    );
    assert_eq!(
        h.state.store().participants().unwrap().len(),
        3,
        "the 4th join stored nothing"
    );
    // Admin API calls with a token count against the same allowance: no guessing at speed.
    let guess = get_with(
        "/api/admin/participants",
        &[("authorization", "Bearer guess-guess-guess-1")],
    );
    let (st, _) = h.send_request("/api/admin/participants", guess).await;
    assert_eq!(st, StatusCode::TOO_MANY_REQUESTS);
    // Another address is not held back by the first one's joins.
    let from_other = Request::builder()
        .method("POST")
        .uri("/api/participants")
        .header("host", HOST)
        .header("origin", ORIGIN)
        .header("content-type", "application/json")
        .extension(axum::extract::ConnectInfo(std::net::SocketAddr::from((
            [10, 9, 9, 9],
            1,
        ))))
        .body(Body::from(json!({"code": "p9"}).to_string()))
        .unwrap();
    assert_eq!(
        h.app.clone().oneshot(from_other).await.unwrap().status(),
        StatusCode::OK
    );
    // Clicks: a burst of 5, then about 1 a second (this test does not follow the reveals).
    for c in Grid::paper().cells() {
        h.revealed.insert((1, c));
    }
    let mut statuses = Vec::new();
    for seq in 1..=8 {
        let (st, _) = h
            .call(
                "POST",
                &clicks_uri("p2"),
                Some(click(1, seq, (seq % 40) as i64 + 1, 3)),
            )
            .await;
        statuses.push(st.as_u16());
    }
    assert_eq!(
        statuses.iter().filter(|&&s| s == 200).count(),
        5,
        "{statuses:?}"
    );
    assert!(statuses[5..].iter().all(|&s| s == 429), "{statuses:?}");
}

#[tokio::test]
async fn every_answer_carries_the_security_headers_and_there_is_a_favicon() {
    let mut h = Harness::new(config(1));
    for uri in [
        "/",
        "/assets/app.js",
        "/favicon.ico",
        "/api/study",
        "/admin",
        "/api/nothing",
        "/api/participants/x",
    ] {
        let req = get_with(uri, &[]);
        let resp = h.app.clone().oneshot(req).await.unwrap();
        let hd = resp.headers();
        let csp = hd["content-security-policy"].to_str().unwrap();
        assert!(
            csp.contains("default-src 'self'") && csp.contains("frame-ancestors 'none'"),
            "{uri}"
        );
        assert!(!csp.contains("unsafe-inline"), "{uri}");
        assert_eq!(hd["x-frame-options"], "DENY", "{uri}");
        assert_eq!(hd["x-content-type-options"], "nosniff", "{uri}");
        assert_eq!(hd["referrer-policy"], "no-referrer", "{uri}");
        if uri.starts_with("/api/participants") || uri.starts_with("/admin") {
            assert_eq!(hd["cache-control"], "no-store", "{uri}");
        }
    }
    let (st, svg) = h.raw("GET", "/favicon.ico", Body::empty()).await;
    assert_eq!(st, StatusCode::OK);
    assert!(svg.contains("<svg"));
    // The pages hold no inline script or style, which the policy would block.
    for uri in ["/", "/admin"] {
        let (_, page) = h.raw("GET", uri, Body::empty()).await;
        assert!(
            !page.contains("<script>") && !page.contains("<style") && !page.contains(" style="),
            "{uri}"
        );
        assert!(
            !page.contains(" onclick=") && !page.contains(" onload="),
            "{uri}"
        );
    }
    // The page's limits come from the server, one set for both.
    let (_, info) = h.call("GET", "/api/study", None).await;
    assert_eq!(
        info["limits"]["text_chars"],
        tidepool_study::codes::MAX_TEXT_CHARS
    );
    let long = "x".repeat(tidepool_study::codes::MAX_TEXT_CHARS + 1);
    let (st, _) = h
        .call("POST", "/api/participants", Some(json!({"code": "p1"})))
        .await;
    assert_eq!(st, StatusCode::OK);
    let (st, e) = h
        .call(
            "POST",
            "/api/participants/p1/finish",
            Some(json!({"scenario": 1})),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{e}");
    h.refused(
        "POST",
        "/api/participants/p1/survey",
        json_body(json!({"answers": {"strategy": long}})),
        StatusCode::BAD_REQUEST,
        "at most 4000",
    )
    .await;
}

/// The recruitment parameters are kept, and the done state points to the completion URL.
#[tokio::test]
async fn prolific_ids_are_stored_and_the_end_points_to_the_completion_url() {
    let mut cfg = config(1);
    cfg.access.completion_url =
        Some("https://app.prolific.test/submissions/complete?cc=C0DE".into());
    let mut h = Harness::new(cfg);
    let join = json!({"code": "5f0c1a2b3c4d5e6f7a8b9c0d",
        "recruitment": {"via": "prolific", "study_id": "S1", "session_id": "sess-9"}});
    let (st, s) = h.call("POST", "/api/participants", Some(join)).await;
    assert_eq!(st, StatusCode::OK, "{s}");
    assert!(s.get("completion_url").is_none(), "not before the end");
    let code = "5f0c1a2b3c4d5e6f7a8b9c0d";
    h.call(
        "POST",
        &format!("/api/participants/{code}/finish"),
        Some(json!({"scenario": 1})),
    )
    .await;
    let (st, s) = h
        .call(
            "POST",
            &format!("/api/participants/{code}/survey"),
            Some(json!({})),
        )
        .await;
    assert_eq!((st, &s["stage"]), (StatusCode::OK, &json!("done")));
    assert_eq!(
        s["completion_url"],
        "https://app.prolific.test/submissions/complete?cc=C0DE"
    );
    let p = &h.state.store().participants().unwrap()[0];
    assert_eq!(p.recruitment.via, "prolific");
    assert_eq!(p.recruitment.study_id.as_deref(), Some("S1"));
    assert_eq!(p.recruitment.session_id.as_deref(), Some("sess-9"));
    h.new_browser();
    let bad = json!({"code": "p2", "recruitment": {"via": "prolific", "study_id": "<x>"}});
    h.refused(
        "POST",
        "/api/participants",
        json_body(bad),
        StatusCode::BAD_REQUEST,
        "study_id",
    )
    .await;
}

/// The admin's state-changing routes: a new resume key needs an admin session (or the
/// token), and neither it nor logout works from another origin, even with the cookie.
#[tokio::test]
async fn admin_writes_need_the_admin_session_and_the_same_origin() {
    let mut h = Harness::new(config(1));
    let (st, _) = h
        .call("POST", "/api/participants", Some(json!({"code": "p1"})))
        .await;
    assert_eq!(st, StatusCode::OK);
    let participant = h.new_browser();
    let resume = "/api/admin/participants/p1/resume";
    // Not logged in: 401, and the participant's session still works afterwards.
    h.refused(
        "POST",
        resume,
        json_body(json!({})),
        StatusCode::UNAUTHORIZED,
        "log in",
    )
    .await;
    let (st, _) = h
        .call("POST", "/api/admin/login", Some(json!({"token": TOKEN})))
        .await;
    assert_eq!(st, StatusCode::NO_CONTENT);
    let admin = h.cookie_header();
    for uri in [
        resume,
        "/api/admin/participants/p1/delete",
        "/api/admin/logout",
    ] {
        for origin in [Some("http://evil.test"), None] {
            let mut b = Request::builder()
                .method("POST")
                .uri(uri)
                .header("host", HOST)
                .header("content-type", "application/json")
                .header("cookie", &admin);
            if let Some(o) = origin {
                b = b.header("origin", o);
            }
            let (st, _) = h.send_request(uri, b.body(Body::from("{}")).unwrap()).await;
            assert_eq!(st, StatusCode::FORBIDDEN, "{uri} from {origin:?}");
        }
    }
    // Nothing happened: the participant's session is alive, the admin still logged in.
    let admin_cookies = std::mem::replace(&mut h.cookies, participant);
    let (st, _) = h.raw("GET", "/api/participants/p1", Body::empty()).await;
    assert_eq!(
        st,
        StatusCode::OK,
        "the cross-origin reset did not end the session"
    );
    h.cookies = admin_cookies;
    let (st, _) = h.raw("GET", "/api/admin/participants", Body::empty()).await;
    assert_eq!(
        st,
        StatusCode::OK,
        "the cross-origin logout did not log out"
    );
}

/// The template study on four fields with two conditions within participants (one assisted)
/// and the background questions; its text, as a study file would hold it.
fn two_condition_study() -> String {
    tidepool_study::study_file::STUDY_TEMPLATE.replace(
        "fields = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]",
        "fields = [1, 2, 3, 4]",
    ) + "\n[[condition]]\nname = \"unassisted\"\n[[condition]]\nname = \"assisted\"\nassist = \"variance_rate\"\n"
}

fn study_config(text: &str) -> StudyConfig {
    let file = tidepool_study::study_file::parse_study_file("study.toml", text).unwrap();
    StudyConfig {
        design: file.design,
        source: Some(("study.toml".into(), text.into())),
        ..config(4)
    }
}

/// Joins `code` with consent given; the new participant's state.
async fn join_consenting(h: &mut Harness, code: &str) -> Value {
    let (st, s) = h
        .call(
            "POST",
            "/api/participants",
            Some(json!({"code": code, "consent": true})),
        )
        .await;
    assert_eq!(st, StatusCode::OK, "{s}");
    s
}

/// Finishes every scenario of `code` with one click each (checked against a mission of
/// the test's own).
async fn play_through(h: &mut Harness, code: &str, fields: &[usize]) {
    for &id in fields {
        let field = h.state.config().field(id).unwrap().clone();
        let mut m = Mission::new(field, h.state.config().mission()).unwrap();
        click_ok(h, &mut m, code, id, 1, Cell::new(10, 10)).await;
        let (st, s) = h
            .call(
                "POST",
                &format!("/api/participants/{code}/finish"),
                Some(json!({"scenario": id})),
            )
            .await;
        assert_eq!(st, StatusCode::OK, "{s}");
    }
}

#[tokio::test]
async fn a_study_file_sets_the_page_consent_conditions_and_survey() {
    let text = two_condition_study();
    let mut h = Harness::new(study_config(&text));
    // The page carries the file's texts (rendered), its consent box and its questions.
    let (st, page) = h.raw("GET", "/", Body::empty()).await;
    assert_eq!(st, StatusCode::OK);
    assert!(
        page.contains("<title>Guiding a sampling robot</title>"),
        "{page}"
    );
    assert!(page.contains("id=\"consent\""), "{page}");
    assert!(page.contains("Taking part is voluntary"), "{page}");
    assert!(page.contains("data-qid=\"background\" data-kind=\"single_choice\""));
    assert!(page.contains("value=\"oceanography or biology\""));
    assert!(!page.contains("<!--@"), "every marker is filled");
    // Without the consent box ticked, nothing is stored.
    h.refused(
        "POST",
        "/api/participants",
        json_body(json!({"code": "P1"})),
        StatusCode::BAD_REQUEST,
        "tick the box",
    )
    .await;
    assert!(h.state.store().participants().unwrap().is_empty());
    join_consenting(&mut h, "P1").await;
    h.new_browser();
    join_consenting(&mut h, "P2").await;
    let ps = h.state.store().participants().unwrap();
    assert!(
        ps.iter()
            .all(|p| p.consent_ms.is_some() && p.study_version == Some(1))
    );
    // Within participants: conditions alternate over the fields and swap between people.
    let names = |p: &tidepool_study::store::ParticipantRow| -> Vec<String> {
        (1..=4).map(|id| p.condition(id).to_string()).collect()
    };
    assert_eq!(
        names(&ps[0]),
        ["unassisted", "assisted", "unassisted", "assisted"]
    );
    assert_eq!(
        names(&ps[1]),
        ["assisted", "unassisted", "assisted", "unassisted"]
    );
    // The admin page shows the study version and each participant's conditions.
    let bearer = format!("Bearer {TOKEN}");
    let (st, page) = h
        .send_request("/admin", get_with("/admin", &[("authorization", &bearer)]))
        .await;
    assert_eq!(st, StatusCode::OK);
    assert!(
        page.contains("Study version 1 of 1: study.toml (SHA-256 "),
        "{page}"
    );
    assert!(
        page.contains(
            "<td class=\"conditions\">1: unassisted, 2: assisted, 3: unassisted, 4: assisted</td>"
        ),
        "{page}"
    );
    assert!(
        page.contains(
            "<td class=\"conditions\">1: assisted, 2: unassisted, 3: assisted, 4: unassisted</td>"
        ),
        "{page}"
    );
    // The survey: the required background, options only, numbers in range.
    play_through(&mut h, "p2", &[1, 2, 3, 4]).await;
    let sv = "/api/participants/p2/survey";
    for (answers, says) in [
        (
            json!({"strategy": "lines"}),
            "Which describes your background best?",
        ),
        (json!({"background": "astrology"}), "not one of its options"),
        (json!({"background": "other", "years": 200}), "from 0 to 80"),
        (
            json!({"background": "other", "colour": "red"}),
            "no question \"colour\"",
        ),
    ] {
        h.refused(
            "POST",
            sv,
            json_body(json!({ "answers": answers })),
            StatusCode::BAD_REQUEST,
            says,
        )
        .await;
    }
    let good = json!({"answers": {"background": "oceanography or biology", "years": 12,
        "strategies": {"chosen": ["maxima"], "other": ""}}});
    let (st, s) = h.call("POST", sv, Some(good)).await;
    assert_eq!((st, &s["stage"]), (StatusCode::OK, &json!("done")), "{s}");
    let p2 = &h.state.store().participants().unwrap()[1];
    let stored = h.state.store().survey(p2.id).unwrap().unwrap();
    assert_eq!(stored.answers["background"], "oceanography or biology");
    assert_eq!(stored.answers["years"], 12.0);
    assert_eq!(stored.strategies, ["maxima"]);
}

#[tokio::test]
async fn withdrawal_and_admin_deletion_remove_runs_from_the_export_and_are_logged() {
    let text = two_condition_study();
    let mut h = Harness::new(study_config(&text));
    join_consenting(&mut h, "P1").await;
    play_through(&mut h, "p1", &[1, 2]).await;
    let p1_browser = h.new_browser();
    join_consenting(&mut h, "P2").await;
    play_through(&mut h, "p2", &[1]).await;
    let p2_browser = h.new_browser();
    join_consenting(&mut h, "P3").await;
    play_through(&mut h, "p3", &[1]).await;
    let scenarios = h.state.config().scenarios.clone();
    let runs = |h: &Harness| -> Vec<(String, usize)> {
        tidepool_study::export::gather(h.state.store(), &scenarios)
            .unwrap()
            .iter()
            .map(|p| (p.participant.code.clone(), p.runs.len()))
            .collect()
    };
    assert_eq!(
        runs(&h),
        [("p1".to_string(), 2), ("p2".into(), 1), ("p3".into(), 1)]
    );
    // Only with the participant's own session, and only when confirmed.
    h.refused(
        "POST",
        "/api/participants/p1/withdraw",
        json_body(json!({"confirm": true})),
        StatusCode::FORBIDDEN,
        "no session",
    )
    .await;
    h.cookies = p1_browser;
    h.refused(
        "POST",
        "/api/participants/p1/withdraw",
        json_body(json!({"confirm": false})),
        StatusCode::BAD_REQUEST,
        "confirm",
    )
    .await;
    let (st, s) = h
        .call(
            "POST",
            "/api/participants/p1/withdraw",
            Some(json!({"confirm": true})),
        )
        .await;
    assert_eq!(
        (st, &s["stage"]),
        (StatusCode::OK, &json!("withdrawn")),
        "{s}"
    );
    // Their session is gone, and the code cannot come back.
    let (st, _) = h.call("GET", "/api/participants/p1", None).await;
    assert_eq!(st, StatusCode::FORBIDDEN);
    h.cookies = p2_browser;
    h.refused(
        "POST",
        "/api/participants",
        json_body(json!({"code": "P1", "consent": true})),
        StatusCode::FORBIDDEN,
        "has withdrawn",
    )
    .await;
    // The admin deletes P3 (confirmed, with the token).
    let bearer = format!("Bearer {TOKEN}");
    let uri = "/api/admin/participants/p3/delete";
    let req = |confirm: bool| {
        Request::builder()
            .method("POST")
            .uri(uri)
            .header("host", HOST)
            .header("origin", ORIGIN)
            .header("content-type", "application/json")
            .header("authorization", &bearer)
            .body(Body::from(json!({ "confirm": confirm }).to_string()))
            .unwrap()
    };
    let (st, _) = h.send_request(uri, req(false)).await;
    assert_eq!(st, StatusCode::BAD_REQUEST);
    let anonymous = Request::builder()
        .method("POST")
        .uri(uri)
        .header("host", HOST)
        .header("origin", ORIGIN)
        .header("content-type", "application/json")
        .body(Body::from(json!({"confirm": true}).to_string()))
        .unwrap();
    let (st, _) = h.send_request(uri, anonymous).await;
    assert_eq!(st, StatusCode::UNAUTHORIZED);
    let (st, body) = h.send_request(uri, req(true)).await;
    assert_eq!(st, StatusCode::OK, "{body}");
    assert_eq!(runs(&h), [("p2".to_string(), 1)]);
    let store = h.state.store();
    for p in store.participants().unwrap() {
        if p.code != "p2" {
            assert!(p.withdrawn_ms.is_some() && p.name.is_none(), "{p:?}");
            assert!(store.clicks(p.id).unwrap().is_empty());
            assert!(store.finishes(p.id).unwrap().is_empty());
        }
    }
    let log: Vec<(String, Option<String>)> = store
        .audit_log()
        .unwrap()
        .into_iter()
        .map(|e| (e.action, e.code))
        .collect();
    assert_eq!(
        log,
        [
            ("study_version".to_string(), None),
            ("withdrawn".into(), Some("p1".into())),
            ("deleted".into(), Some("p3".into())),
        ]
    );
    // The admin's survey and click exports agree.
    let uri = "/api/admin/export/clicks.csv";
    let (_, csv) = h
        .send_request(uri, get_with(uri, &[("authorization", &bearer)]))
        .await;
    assert!(!csv.contains("p1,") && !csv.contains("p3,"), "{csv}");
    assert!(csv.contains("p2,"), "{csv}");
}

#[test]
fn a_changed_study_file_on_an_existing_database_is_refused_unless_a_new_version_is_asked() {
    let dir = std::env::temp_dir().join(format!("tidepool-versions-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("study.sqlite");
    let text = two_condition_study();
    let start = |text: &str, new_version: bool| {
        let cfg = StudyConfig {
            new_study_version: new_version,
            ..study_config(text)
        };
        AppState::new(cfg, Store::open(&db).unwrap()).map(|s| s.config().study_version)
    };
    assert_eq!(start(&text, false).unwrap(), 1);
    assert_eq!(start(&text, false).unwrap(), 1, "the same file again");
    let changed = text.replace("budget = 190", "budget = 150");
    let e = start(&changed, false).unwrap_err();
    assert!(
        matches!(&e, StudyError::StudyChanged { version: 1, was, now }
            if was.contains("study.toml") && now.contains("study.toml")),
        "{e}"
    );
    assert_eq!(start(&changed, true).unwrap(), 2);
    assert_eq!(start(&changed, false).unwrap(), 2);
    // The built-in study is another study too.
    let builtin = AppState::new(config(4), Store::open(&db).unwrap());
    assert!(builtin.unwrap_err().to_string().contains("differs"));
    let versions = Store::open(&db).unwrap().study_versions().unwrap();
    assert_eq!(versions.len(), 2);
    assert_eq!(versions[1].text, changed);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[tokio::test]
async fn assisted_clicks_get_the_planners_cell_and_record_whether_it_was_taken() {
    use tidepool_core::planner::{PlannerKind, PlannerOpts};
    let mut h = Harness::new(study_config(&two_condition_study()));
    let s = join_consenting(&mut h, "P1").await;
    // Participant 0: field 1 unassisted, field 2 assisted (variance_rate).
    assert!(s["scenario"].get("assisted").is_none(), "{s}");
    assert!(s["scenario"].get("suggestion").is_none(), "{s}");
    let field = |h: &Harness, id| h.state.config().field(id).unwrap().clone();
    let mut m1 = Mission::new(field(&h, 1), h.state.config().mission()).unwrap();
    let a = click_ok(&mut h, &mut m1, "p1", 1, 1, Cell::new(10, 10)).await;
    assert!(
        a.get("suggestion").is_none(),
        "no suggestion unassisted: {a}"
    );
    let (_, s) = h
        .call(
            "POST",
            "/api/participants/p1/finish",
            Some(json!({"scenario": 1})),
        )
        .await;
    assert_eq!(s["scenario"]["id"], 2);
    assert_eq!(s["scenario"]["assisted"], true);
    // The suggestion is what the robots' own planner picks in this state, seeded by
    // participant, scenario and click count: a cell with no value.
    let pid = h.state.store().participants().unwrap()[0].id as u64;
    let mut m2 = Mission::new(field(&h, 2), h.state.config().mission()).unwrap();
    let robot = |m: &Mission| {
        let mut p = PlannerKind::VarianceRate.build(&PlannerOpts::default());
        let index = (2u64 << 32) | m.waypoints().len() as u64;
        let mut rng = tidepool_core::rng::stream(pid, "assist", index);
        p.next_waypoint(&m.view(), &mut rng).unwrap().waypoint
    };
    let cell_of = |v: &Value| {
        let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["col", "row"], "a suggestion is a cell only: {v}");
        Cell::new(
            v["col"].as_u64().unwrap() as usize,
            v["row"].as_u64().unwrap() as usize,
        )
    };
    let first = cell_of(&s["scenario"]["suggestion"]);
    assert_eq!(first, robot(&m2));
    // Taken, then declined.
    let a = click_ok(&mut h, &mut m2, "p1", 2, 1, first).await;
    let second = cell_of(&a["suggestion"]);
    assert_eq!(second, robot(&m2));
    let elsewhere = if second == Cell::new(0, 0) {
        Cell::new(1, 0)
    } else {
        Cell::new(0, 0)
    };
    let a = click_ok(&mut h, &mut m2, "p1", 2, 2, elsewhere).await;
    assert_eq!(cell_of(&a["suggestion"]), robot(&m2));
    // A reload shows the same suggestion for the same state.
    let (_, again) = h.call("GET", "/api/participants/p1", None).await;
    assert_eq!(again["scenario"]["suggestion"], a["suggestion"]);
    let p = &h.state.store().participants().unwrap()[0];
    let clicks = h.state.store().clicks(p.id).unwrap();
    let on2: Vec<_> = clicks.iter().filter(|c| c.scenario == 2).collect();
    let s1 = on2[0].suggestion.unwrap();
    assert_eq!((s1.col, s1.row, s1.taken), (first.col, first.row, true));
    let s2 = on2[1].suggestion.unwrap();
    assert_eq!((s2.col, s2.row, s2.taken), (second.col, second.row, false));
    assert!(s1.decide_ms >= 0 && s2.decide_ms >= 0);
    assert!(
        clicks
            .iter()
            .filter(|c| c.scenario == 1)
            .all(|c| c.suggestion.is_none())
    );
    // The export says which condition each click was in and what was suggested.
    let all = tidepool_study::export::gather(h.state.store(), &h.state.config().scenarios).unwrap();
    let csv = tidepool_study::export::clicks_csv(&all).unwrap();
    let row = format!("p1,2,false,1,{},{},", first.col, first.row);
    let line = csv.lines().find(|l| l.starts_with(&row)).unwrap();
    assert!(
        line.contains(&format!(",assisted,{},{},true,", first.col, first.row)),
        "{line}"
    );
}

/// A request with the given `Host` and a matching `Origin`, as a DNS-rebinding page's
/// browser would send it; status, headers and body.
async fn from_host(
    app: &Router,
    host: &str,
    method: &str,
    uri: &str,
    body: Option<Value>,
) -> (StatusCode, axum::http::HeaderMap, String) {
    let req = Request::builder()
        .method(method)
        .uri(uri)
        .header("host", host)
        .header("origin", format!("http://{host}"))
        .header("content-type", "application/json")
        .body(body.map_or_else(Body::empty, |b| Body::from(b.to_string())))
        .unwrap();
    let resp = app.clone().oneshot(req).await.unwrap();
    let (status, headers) = (resp.status(), resp.headers().clone());
    let bytes = resp.into_body().collect().await.unwrap().to_bytes();
    (
        status,
        headers,
        String::from_utf8_lossy(&bytes).into_owned(),
    )
}

/// The rebinding request (`Host: rebind.example:1` with its own `Origin`) creates
/// no participant and no session, with or without a public URL; addresses, `localhost`,
/// the public URL's host and configured names are served.
#[tokio::test]
async fn requests_for_a_host_name_the_server_does_not_know_are_refused() {
    let join = || Some(json!({"code": "rebound"}));
    for public in [None, Some("https://study.example.org")] {
        let mut cfg = config(1);
        cfg.access.hosts.clear();
        cfg.access.public_url = public.map(str::to_string);
        let state = AppState::new(cfg, Store::open_in_memory().unwrap()).unwrap();
        let router = app(state.clone());
        for (method, uri, body) in [
            ("POST", "/api/participants", join()),
            ("GET", "/api/study", None),
            ("GET", "/", None),
        ] {
            let (st, h, text) = from_host(&router, "rebind.example:1", method, uri, body).await;
            assert_eq!(
                st,
                StatusCode::MISDIRECTED_REQUEST,
                "{method} {uri}: {text}"
            );
            assert!(h.get("set-cookie").is_none());
            assert!(text.contains("does not answer to the host name"), "{text}");
        }
        // A name that only ends like a known one is still unknown.
        let (st, _, _) = from_host(&router, "localhost.rebind.example", "GET", "/", None).await;
        assert_eq!(st, StatusCode::MISDIRECTED_REQUEST);
        assert!(state.store().participants().unwrap().is_empty());
        for host in ["127.0.0.1:8080", "localhost:8080", "[::1]:8080", "10.1.2.3"] {
            let (st, _, text) = from_host(&router, host, "GET", "/api/study", None).await;
            assert_eq!(st, StatusCode::OK, "{host}: {text}");
        }
        if let Some(url) = public {
            let host = url.strip_prefix("https://").unwrap();
            let (st, _, text) = from_host(&router, host, "GET", "/api/study", None).await;
            assert_eq!(st, StatusCode::OK, "{host}: {text}");
        }
    }
    // A lab machine's own name, once configured, joins like an address does.
    let state = AppState::new(config(1), Store::open_in_memory().unwrap()).unwrap();
    let router = app(state.clone());
    let (st, h, text) = from_host(
        &router,
        "study.test:8080",
        "POST",
        "/api/participants",
        join(),
    )
    .await;
    assert_eq!(st, StatusCode::OK, "{text}");
    assert!(h.get("set-cookie").is_some());
    let (st, _, _) = from_host(&router, "127.0.0.1:9", "POST", "/api/participants", join()).await;
    assert_ne!(st, StatusCode::MISDIRECTED_REQUEST);
}

/// A method a route lacks is 405 with `Allow`, before any other check (not the 415 of the
/// same-origin rule); the same-origin rule still holds for the methods a route has.
#[tokio::test]
async fn a_method_a_route_lacks_is_answered_405_with_allow() {
    let state = AppState::new(config(1), Store::open_in_memory().unwrap()).unwrap();
    let router = app(state.clone());
    let bare = |method: &str, uri: &str| {
        let req = Request::builder()
            .method(method)
            .uri(uri)
            .header("host", HOST)
            .body(Body::empty())
            .unwrap();
        router.clone().oneshot(req)
    };
    let gets = ["/api/study", "/", "/admin", "/api/participants/p1"];
    let posts = ["/api/participants", "/api/participants/p1/withdraw"];
    for (uri, allowed) in gets
        .iter()
        .map(|u| (u, "GET"))
        .chain(posts.iter().map(|u| (u, "POST")))
    {
        for method in ["DELETE", "PUT", "PATCH"] {
            let resp = bare(method, uri).await.unwrap();
            assert_eq!(
                resp.status(),
                StatusCode::METHOD_NOT_ALLOWED,
                "{method} {uri}"
            );
            let allow = resp
                .headers()
                .get("allow")
                .map(|v| v.to_str().unwrap().to_string());
            assert!(
                allow.as_deref().is_some_and(|a| a.contains(allowed)),
                "{method} {uri}: Allow {allow:?}"
            );
        }
    }
    // A form POST is still refused by the same-origin rule.
    let req = Request::builder()
        .method("POST")
        .uri("/api/participants")
        .header("host", HOST)
        .header("origin", ORIGIN)
        .header("content-type", "application/x-www-form-urlencoded")
        .body(Body::from("code=p1"))
        .unwrap();
    let resp = router.clone().oneshot(req).await.unwrap();
    assert_eq!(resp.status(), StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert!(state.store().participants().unwrap().is_empty());
}

/// Scenario 1 with land: the top-left corner (where the paper's start is), a wall at
/// column 10 from row 0 to row 18 (open at the top), and a one-cell lake ringed by land.
fn coast_field() -> Field {
    let f = field(1);
    let g = *f.grid();
    let lake = Cell::new(30, 5);
    let land = g
        .cells()
        .map(|c| {
            let corner = c.col <= 1 && c.row >= 19;
            let wall = c.col == 10 && c.row <= 18;
            let ring = c.col.abs_diff(lake.col) <= 1 && c.row.abs_diff(lake.row) <= 1 && c != lake;
            corner || wall || ring
        })
        .collect();
    Field::with_land(g, f.values().to_vec(), land).unwrap()
}

#[tokio::test]
async fn land_is_drawn_refused_and_travelled_round_with_the_missions_rules() {
    let mut cfg = config(1);
    cfg.scenarios[0].field = coast_field();
    let mut h = Harness::new(cfg);
    let code = "L01";
    let (st, s) = h
        .call("POST", "/api/participants", Some(json!({"code": code})))
        .await;
    assert_eq!(st, StatusCode::OK, "{s}");
    let scn = &s["scenario"];
    let truth = coast_field();
    let land: Vec<Value> = truth
        .grid()
        .cells()
        .filter(|&c| truth.is_land(c))
        .map(|c| json!({"col": c.col, "row": c.row}))
        .collect();
    assert_eq!(scn["land"], Value::Array(land));
    // The start (0, 20) is land: the nearest water is two cells away at (0, 18) and at
    // (2, 20); the lower flat index (738 < 822) wins.
    let rules = MissionConfig {
        max_waypoints: 1000,
        ..MissionConfig::default()
    };
    let mut m = Mission::new(truth.clone(), rules).unwrap();
    assert_eq!(
        scn["start"],
        json!({"col": m.start().col, "row": m.start().row})
    );
    assert_eq!(m.start(), Cell::new(0, 18));
    assert_eq!(scn["track"], json!([{"col": 0, "row": 18}]));
    // Values of 11000.5 to 11860.5 leave the 0..20 scale: drawn on 11000..11900 (whole
    // hundreds), no cell's value.
    assert_eq!(scn["value_range"], json!([11000.0, 11900.0]));
    // A click on land and one on the cut-off lake are refused and change nothing.
    let u = clicks_uri(code);
    let conflict = StatusCode::CONFLICT;
    h.refused(
        "POST",
        &u,
        json_body(click(1, 1, 10, 5)),
        conflict,
        "is land",
    )
    .await;
    h.refused(
        "POST",
        &u,
        json_body(click(1, 1, 30, 5)),
        conflict,
        "cannot be reached over water",
    )
    .await;
    // East across the wall: the leg goes up round its top, and the state's track follows.
    let a = click_ok(&mut h, &mut m, code, 1, 1, Cell::new(14, 10)).await;
    let leg: Vec<Value> = m
        .leg(0)
        .iter()
        .map(|c| json!({"col": c.col, "row": c.row}))
        .collect();
    assert_eq!(a["leg"], Value::Array(leg.clone()));
    assert!(m.leg(0).iter().any(|c| c.row >= 19), "round the wall's top");
    let (_, s) = h
        .call("GET", &format!("/api/participants/{code}"), None)
        .await;
    assert_eq!(s["scenario"]["track"], Value::Array(leg));
}
