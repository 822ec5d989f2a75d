//! End-to-end tests of the participant page in a real headless Chromium (issue 3, item 6):
//! `tidepool serve` on a free port, chromedriver on another, fantoccini driving the page
//! with real pointer events on the canvas, and the server asked over plain HTTP whether
//! the page shows what it stored.
//!
//! Needs Debian's `chromium` and `chromium-driver` (scripts/test installs them). Without them
//! the tests fail, unless TIDEPOOL_SKIP_BROWSER=1 asks to skip them.

use std::fs::{self, File};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use fantoccini::actions::{InputSource, MOUSE_BUTTON_LEFT, MouseActions, PointerAction};
use fantoccini::elements::Element;
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
// Without the background-networking flags Chromium keeps calling hosts this network refuses.
const CHROMIUM_ARGS: &str = "--headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --window-size=1280,800";
const TIMEOUT: Duration = Duration::from_secs(10);
const BUDGET: i64 = 190;
const ADMIN_TOKEN: &str = "browser-test-admin-token";

/// True when Chromium and ChromeDriver are installed. Without them every browser test fails
/// (a test that never ran must not read "ok"), unless TIDEPOOL_SKIP_BROWSER=1 says to skip
/// them on purpose: then each says so on stderr and returns.
fn browser_available() -> bool {
    let missing: Vec<&str> = [CHROMIUM, CHROMEDRIVER]
        .into_iter()
        .filter(|p| !Path::new(p).exists())
        .collect();
    if missing.is_empty() {
        return true;
    }
    let skip = std::env::var("TIDEPOOL_SKIP_BROWSER").is_ok_and(|v| v == "1");
    assert!(
        skip,
        "{missing:?} missing: install Debian's chromium and chromium-driver (./scripts/test \
         does), or set TIDEPOOL_SKIP_BROWSER=1 to skip the browser tests on purpose"
    );
    eprintln!("SKIPPED (TIDEPOOL_SKIP_BROWSER=1): {missing:?} not installed");
    false
}

/// What the page shows: stage, title, counters, message and the grid's data attributes.
#[derive(serde::Deserialize, Debug, Clone, PartialEq)]
struct Page {
    stage: String,
    title: String,
    recorded: i64,
    remaining: i64,
    low: bool,
    message: String,
    cols: i64,
    rows: i64,
    revealed: i64,
    next_seq: i64,
}

impl Page {
    /// Samples recorded, samples remaining, next click number: what the server must agree on.
    fn counts(&self) -> (i64, i64, i64) {
        (self.recorded, self.remaining, self.next_seq)
    }
}

const READ_PAGE: &str = r#"
    const $ = (id) => document.getElementById(id), g = $('grid');
    return {stage: document.body.dataset.stage, title: $('scenario-title').textContent,
        recorded: +$('recorded').textContent, remaining: +$('remaining').textContent,
        low: $('remaining').classList.contains('low'), message: $('message').textContent,
        cols: +g.dataset.cols || 0, rows: +g.dataset.rows || 0,
        revealed: +g.dataset.revealed || 0, next_seq: +g.dataset.nextSeq || 0};"#;

/// The test's own empty folder.
fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tidepool-browser-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// A child in its own process group, killed with the whole group on drop, so that no
/// server, driver or browser outlives a failed test.
struct Proc(Child);

impl Proc {
    fn spawn(cmd: &mut Command) -> Proc {
        let child = cmd.process_group(0).spawn();
        Proc(child.unwrap_or_else(|e| panic!("spawning {cmd:?}: {e}")))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        // killpg, not `kill -KILL -PGID`: procps-ng 4.0.2's kill reads that as kill(-1, SIGKILL),
        // which ends every process on the machine (seen here).
        if let Ok(pgid) = i32::try_from(self.0.id())
            && pgid > 1
        {
            // SAFETY: a plain system call on a process group this test created.
            unsafe { libc::killpg(pgid, libc::SIGKILL) };
        }
        let _ = self.0.wait();
    }
}

/// One test's world: a server on its own database, a chromedriver, a browser session.
struct World {
    c: Client,
    base: String,
    dir: PathBuf,
    driver_port: u16,
    _server: (Proc, BufReader<ChildStdout>),
    _driver: Proc,
}

/// A new browser session on the chromedriver at `port`, with its own empty profile `profile`.
async fn browser(port: u16, profile: &Path) -> Client {
    let mut args: Vec<String> = CHROMIUM_ARGS.split_whitespace().map(String::from).collect();
    args.push(format!("--user-data-dir={}", profile.display()));
    // "ignore": a confirm dialog waits for the test, never dismissed behind its back.
    let caps = json!({
        "goog:chromeOptions": {"binary": CHROMIUM, "args": args},
        "unhandledPromptBehavior": "ignore",
    });
    // A loaded machine has once reset the first session request (CI, 2026-12-22, while a
    // build ran beside it): ask up to three times before failing the test.
    let mut last = None;
    for attempt in 0..3 {
        if attempt > 0 {
            tokio::time::sleep(Duration::from_secs(1)).await;
        }
        let connector = hyper_util::client::legacy::connect::HttpConnector::new();
        match ClientBuilder::new(connector)
            .capabilities(caps.as_object().unwrap().clone())
            .connect(&format!("http://127.0.0.1:{port}"))
            .await
        {
            Ok(client) => return client,
            Err(e) => last = Some(e),
        }
    }
    panic!("no chromedriver session after 3 tries: {:?}", last.unwrap())
}

impl World {
    async fn new(name: &str) -> World {
        World::with_args(name, &[]).await
    }

    /// A world whose server gets `extra` arguments.
    async fn with_args(name: &str, extra: &[String]) -> World {
        World::in_dir(fresh_dir(name), extra).await
    }

    /// A world whose server runs the study file `text` (`serve --study`), written as
    /// `study.toml` into the test's folder; its scenario folder is made there.
    async fn with_study(name: &str, text: &str) -> World {
        let dir = fresh_dir(name);
        let file = dir.join("study.toml");
        fs::write(&file, text).unwrap();
        World::in_dir(dir, &["--study".into(), file.display().to_string()]).await
    }

    /// A world in `dir` (empty) whose server gets `extra` arguments.
    async fn in_dir(dir: PathBuf, extra: &[String]) -> World {
        let (server, base) = start_server(&dir, extra);
        let (driver, port) = start_driver(&dir);
        let c = browser(port, &dir.join("chromium")).await;
        World {
            c,
            base,
            dir,
            driver_port: port,
            _server: server,
            _driver: driver,
        }
    }

    /// A world whose study's scenarios are generated on a `cols` x `rows` area.
    async fn on_area(name: &str, cols: i64, rows: i64) -> World {
        let dir = fresh_dir(name);
        let made = Command::new(env!("CARGO_BIN_EXE_tidepool"))
            .args(["scenarios", "--cols", &cols.to_string()])
            .args(["--rows", &rows.to_string(), "--out"])
            .arg(dir.join("scenarios"))
            .output()
            .unwrap();
        assert!(
            made.status.success(),
            "{}",
            String::from_utf8_lossy(&made.stderr)
        );
        World::in_dir(dir, &[]).await
    }

    /// A second browser (another profile: no cookies, no storage) on the same study, as a
    /// World of its own that shares this one's server and driver.
    async fn second_browser(&self) -> Client {
        browser(self.driver_port, &self.dir.join("chromium-2")).await
    }

    /// Ends the browser session, stops the processes and removes the test's files.
    async fn close(self) {
        self.c.clone().close().await.expect("closing the session");
        let dir = self.dir.clone();
        drop(self);
        let _ = fs::remove_dir_all(dir);
    }

    async fn el(&self, id: &str) -> Element {
        self.c.find(Locator::Id(id)).await.expect(id)
    }

    async fn page(&self) -> Page {
        let v = self.c.execute(READ_PAGE, vec![]).await;
        serde_json::from_value(v.expect("reading the page")).expect("the page's state")
    }

    /// Polls the page until `ok` holds, failing after TIMEOUT with the last state seen.
    async fn wait(&self, what: &str, ok: impl Fn(&Page) -> bool) -> Page {
        let t0 = Instant::now();
        loop {
            let p = self.page().await;
            if ok(&p) {
                return p;
            }
            assert!(t0.elapsed() < TIMEOUT, "no {what} in time; page: {p:?}");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// Welcome page, a code typed in, Start: the scenario screen.
    async fn enter(&self, code: &str) -> Page {
        self.c.goto(&self.base).await.unwrap();
        self.wait("welcome page", |p| p.stage == "welcome").await;
        for (id, text) in [("code", code), ("name", "Browser Test")] {
            self.el(id).await.send_keys(text).await.unwrap();
        }
        self.el("start").await.click().await.unwrap();
        self.wait("scenario screen", |p| p.stage == "scenario")
            .await
    }

    /// A real pointer press and release on the centre of a square; waits for the answer.
    async fn click_cell(&self, col: i64, row: i64) -> Page {
        let before = self.page().await;
        self.press_cell(&before, col, row).await;
        let seq = before.next_seq;
        let what = format!("click {seq} on ({col}, {row})");
        let p = self.wait(&what, |p| p.next_seq == seq + 1).await;
        assert!(p.recorded > before.recorded, "{before:?} -> {p:?}");
        assert_eq!(p.recorded + p.remaining, BUDGET, "{p:?}");
        assert_eq!((p.revealed, p.low), (p.recorded, p.remaining < 50), "{p:?}");
        p
    }

    /// A real pointer press and release on the centre of a square of the page `before`.
    async fn press_cell(&self, before: &Page, col: i64, row: i64) {
        let grid = self.el("grid").await;
        let (_, _, w, h) = grid.rectangle().await.unwrap();
        let (cw, ch) = (w / before.cols as f64, h / before.rows as f64);
        // Offsets from the element's centre; row 0 is drawn at the bottom.
        let x = (col as f64 + 0.5) * cw - w / 2.0;
        let y = ((before.rows - 1 - row) as f64 + 0.5) * ch - h / 2.0;
        let mouse = MouseActions::new("mouse".into())
            .then(PointerAction::MoveToElement {
                element: grid,
                duration: None,
                x,
                y,
            })
            .then(PointerAction::Down {
                button: MOUSE_BUTTON_LEFT,
            })
            .then(PointerAction::Up {
                button: MOUSE_BUTTON_LEFT,
            });
        self.c.perform_actions(mouse).await.unwrap();
    }

    /// Presses Finish; when the page asks for confirmation, checks the question and accepts.
    async fn finish(&self, expect_confirm: bool) {
        self.el("finish").await.click().await.unwrap();
        if expect_confirm {
            self.accept_confirm("samples left").await;
        }
    }

    /// Waits for the page's confirm dialog, checks that it asks about `about`, and accepts.
    async fn accept_confirm(&self, about: &str) {
        let t0 = Instant::now();
        let text = loop {
            match self.c.get_alert_text().await {
                Ok(t) => break t,
                Err(e) => assert!(t0.elapsed() < TIMEOUT, "no confirm dialog: {e}"),
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        };
        assert!(text.contains(about), "{text}");
        self.c.accept_alert().await.unwrap();
    }

    /// Waits for the scenario screen with this title.
    async fn reach(&self, title: &str) -> Page {
        self.wait(title, |p| p.stage == "scenario" && p.title == title)
            .await
    }

    /// The server's samples, budget left and next seq on the participant's current scenario.
    async fn server_counts(&self, code: &str) -> (i64, i64, i64) {
        let st = self.server_state(code).await;
        let sc = &st["scenario"];
        let n = sc["samples"].as_array().map_or(-1, |a| a.len() as i64);
        let num = |k: &str| sc[k].as_i64().unwrap_or(-1);
        (n, num("budget_left"), num("next_seq"))
    }

    /// The browser's session cookie (HttpOnly: the page cannot read it, WebDriver can).
    async fn session_cookie(&self) -> String {
        let c = self.c.get_named_cookie("tidepool_session").await;
        let c = c.expect("the browser holds a session cookie");
        assert_eq!(c.http_only(), Some(true), "the session cookie is HttpOnly");
        format!("tidepool_session={}", c.value())
    }

    /// The participant's State as the server has it, over a bare HTTP/1.1 request with this
    /// browser's session cookie.
    async fn server_state(&self, code: &str) -> Value {
        let cookie = self.session_cookie().await;
        let (status, body) = http_get(&self.base, &format!("/api/participants/{code}"), &cookie);
        assert_eq!(status, 200, "{body}");
        serde_json::from_str(&body).unwrap_or_else(|e| panic!("{e}: {body}"))
    }

    /// The waypoints the server holds for `code`'s present scenario, in order.
    async fn server_waypoints(&self, code: &str) -> Vec<(i64, i64)> {
        let st = self.server_state(code).await;
        let to_cell = |c: &Value| (c["col"].as_i64().unwrap(), c["row"].as_i64().unwrap());
        st["scenario"]["waypoints"]
            .as_array()
            .unwrap()
            .iter()
            .map(to_cell)
            .collect()
    }
}

/// A GET over a bare HTTP/1.1 connection to `base` (`http://host:port/`): status and body.
fn http_get(base: &str, path: &str, cookie: &str) -> (u16, String) {
    let addr = &base["http://".len()..base.len() - 1];
    let mut s = TcpStream::connect(addr).unwrap();
    let req = format!(
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nCookie: {cookie}\r\nConnection: close\r\n\r\n"
    );
    s.write_all(req.as_bytes()).unwrap();
    let mut resp = String::new();
    s.read_to_string(&mut resp).unwrap();
    let (head, body) = resp.split_once("\r\n\r\n").expect("an HTTP response");
    let status = head
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (status, body.to_string())
}

/// `tidepool serve` on a fresh database and scenario folder; its address from the first line.
fn start_server(dir: &Path, extra: &[String]) -> ((Proc, BufReader<ChildStdout>), String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_tidepool"));
    cmd.arg("serve").args(extra);
    cmd.args([
        "--bind",
        "127.0.0.1:0",
        "--admin-token",
        ADMIN_TOKEN,
        "--db",
    ])
    .arg(dir.join("study.sqlite"));
    // A study file names its own scenario folder (clap refuses --scenarios with it).
    if !extra.iter().any(|a| a == "--study") {
        cmd.arg("--scenarios").arg(dir.join("scenarios"));
    }
    cmd.stdout(Stdio::piped())
        .stderr(File::create(dir.join("server.log")).unwrap());
    let mut proc = Proc::spawn(&mut cmd);
    // Kept open: the server must never write into a closed pipe.
    let mut out = BufReader::new(proc.0.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    let Some(base) = line.strip_prefix("listening on ") else {
        let log = fs::read_to_string(dir.join("server.log")).unwrap_or_default();
        panic!("unexpected first line {line:?}; server log:\n{log}");
    };
    let base = base.trim().to_string();
    ((proc, out), base)
}

/// chromedriver on a free port, polled until it accepts connections.
fn start_driver(dir: &Path) -> (Proc, u16) {
    let port = TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr());
    let port = port.unwrap().port();
    let proc = Proc::spawn(
        Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(File::create(dir.join("chromedriver.log")).unwrap()),
    );
    let t0 = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(t0.elapsed() < TIMEOUT, "no chromedriver on {port}");
        std::thread::sleep(Duration::from_millis(20));
    }
    (proc, port)
}

#[tokio::test]
async fn welcome_then_three_clicks_on_the_canvas_match_the_server() {
    if !browser_available() {
        return;
    }
    let w = World::new("clicks").await;
    let p = w.enter("E2E-CLICKS").await;
    assert_eq!(
        (p.title.as_str(), p.cols, p.rows),
        ("Scenario 1 of 12", 41, 21)
    );
    assert_eq!(p.recorded + p.remaining, BUDGET, "{p:?}");
    let cells = [(10, 20), (10, 10), (30, 5)];
    for (col, row) in cells {
        w.click_cell(col, row).await;
    }
    let p = w.page().await;
    assert_eq!(w.server_counts("E2E-CLICKS").await, p.counts());
    // The server got exactly the squares under the pointer: the canvas maps rows bottom-up.
    assert_eq!(w.server_waypoints("E2E-CLICKS").await, cells);
    w.close().await;
}

/// A study on a 201 x 101 area (20,301 cells, the size of a 2 km x 1 km bay at 10 m): the
/// canvas takes every square under the pointer, corners and middle, as on the paper's grid.
#[tokio::test]
async fn on_a_201_by_101_area_each_click_takes_the_square_under_the_pointer() {
    if !browser_available() {
        return;
    }
    let w = World::on_area("large", 201, 101).await;
    let p = w.enter("E2E-LARGE").await;
    assert_eq!((p.cols, p.rows), (201, 101));
    // Two short hops from the start, then the corner farthest from it (the canvas's far
    // edge; the budget of 190 cells ends on the way).
    let st = w.server_state("E2E-LARGE").await;
    let start = &st["scenario"]["start"];
    let (c0, r0) = (
        start["col"].as_i64().unwrap(),
        start["row"].as_i64().unwrap(),
    );
    let step = |d: i64, lim: i64, v: i64| if v + d < lim { v + d } else { v - d };
    let (c1, r1) = (step(3, 201, c0), step(2, 101, r0));
    let (c2, r2) = (step(4, 201, c1), step(5, 101, r1));
    let far = (
        if c0 < 100 { 200 } else { 0 },
        if r0 < 50 { 100 } else { 0 },
    );
    let cells = [(c1, r1), (c2, r2), far];
    for (col, row) in cells {
        w.click_cell(col, row).await;
    }
    assert_eq!(w.server_waypoints("E2E-LARGE").await, cells);
    assert_eq!(w.server_counts("E2E-LARGE").await, w.page().await.counts());
    w.close().await;
}

/// Each animation frame moves the pointer to another square (every move redraws the
/// canvas, as a participant's hover does) and keeps the frame's interval and the redraw's
/// script time; ends after `arguments[0]` frames.
const FRAME_TIMES: &str = r#"
const frames = arguments[0], done = arguments[arguments.length - 1];
const g = document.getElementById("grid"), r = g.getBoundingClientRect();
const cols = arguments[1], rows = arguments[2];
const interval = [], script = [];
let last = null, i = 0;
function frame(t) {
  if (last !== null) interval.push(t - last);
  last = t;
  const x = r.left + (((i * 37) % cols) + 0.5) * r.width / cols;
  const y = r.top + (((i * 13) % rows) + 0.5) * r.height / rows;
  const t0 = performance.now();
  g.dispatchEvent(new PointerEvent("pointermove", { clientX: x, clientY: y, bubbles: true, pointerType: "mouse" }));
  script.push(performance.now() - t0);
  if (++i < frames) requestAnimationFrame(frame); else done({ interval, script });
}
requestAnimationFrame(frame);
"#;

/// A measurement, not a check of speed (run by hand, see docs/results/issue28): the frame
/// intervals and redraw times while the pointer moves over a 201 x 101 study with its budget
/// spent, beside the paper's 41 x 21, printed as one JSON line per grid.
#[tokio::test]
#[ignore = "a measurement: cargo test -p tidepool --test it -- --ignored frame_times --nocapture"]
async fn frame_times_of_the_canvas_on_a_201_by_101_area_and_the_papers_grid() {
    assert!(
        browser_available(),
        "no Chromium and chromedriver: ./scripts/test installs them"
    );
    for (cols, rows) in [(41i64, 21i64), (201, 101)] {
        let w = World::on_area(&format!("frames-{cols}"), cols, rows).await;
        let p = w.enter("E2E-FRAMES").await;
        assert_eq!((p.cols, p.rows), (cols, rows));
        // Hops of about 12 squares spend most of the budget (all of it would move the page
        // to the next scenario): the canvas then holds some 160 revealed squares.
        let st = w.server_state("E2E-FRAMES").await;
        let start = &st["scenario"]["start"];
        let (mut col, r0) = (
            start["col"].as_i64().unwrap(),
            start["row"].as_i64().unwrap(),
        );
        // Rows three apart, up from the start's and then down from it: each hop is new water.
        let mut lines = (r0..rows)
            .step_by(3)
            .chain((0..(r0 - 2).max(0)).rev().step_by(3));
        let mut row = lines.next().unwrap();
        let mut dc = if col < cols / 2 { 12 } else { -12 };
        while w.page().await.remaining > 30 {
            if (0..cols).contains(&(col + dc)) {
                col += dc;
            } else {
                dc = -dc;
                row = lines.next().expect("rows left for the budget");
            }
            w.click_cell(col, row).await;
        }
        let frames = 240;
        let v =
            w.c.execute_async(FRAME_TIMES, vec![json!(frames), json!(cols), json!(rows)])
                .await
                .expect("timing the frames");
        let times = |k: &str| -> Vec<f64> {
            let mut t: Vec<f64> = v[k]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            t.sort_by(f64::total_cmp);
            t
        };
        let (interval, script) = (times("interval"), times("script"));
        assert_eq!((interval.len(), script.len()), (frames - 1, frames));
        let q = |t: &[f64], f: f64| t[((t.len() - 1) as f64 * f).round() as usize];
        println!(
            "{}",
            json!({
                "cols": cols, "rows": rows, "revealed": w.page().await.revealed, "frames": frames,
                "frame_ms_median": q(&interval, 0.5), "frame_ms_p95": q(&interval, 0.95),
                "frame_ms_max": q(&interval, 1.0),
                "redraw_ms_median": q(&script, 0.5), "redraw_ms_p95": q(&script, 0.95),
            })
        );
        w.close().await;
    }
}

#[tokio::test]
async fn spending_the_budget_or_confirming_finish_moves_to_the_next_scenario() {
    if !browser_available() {
        return;
    }
    let w = World::new("finish").await;
    let mut p = w.enter("E2E-FINISH").await;
    // Sweeps across the lake reveal about 40 squares each: the budget runs out.
    let sweeps = [
        (40, 20),
        (40, 16),
        (0, 16),
        (0, 12),
        (40, 12),
        (40, 8),
        (0, 8),
        (0, 4),
        (40, 4),
    ];
    for (col, row) in sweeps {
        if p.remaining > 0 {
            p = w.click_cell(col, row).await;
        }
    }
    assert_eq!((p.recorded, p.remaining, p.low), (BUDGET, 0, true), "{p:?}");
    assert!(p.message.contains("No samples left"), "{p:?}");
    w.finish(false).await; // nothing left: no question asked
    let p = w.reach("Scenario 2 of 12").await;
    assert_eq!((p.recorded, p.remaining, p.next_seq), (0, BUDGET, 1));
    // Budget left: the page asks first.
    w.click_cell(5, 15).await;
    w.finish(true).await;
    w.reach("Scenario 3 of 12").await;
    let st = w.server_state("E2E-FINISH").await;
    assert_eq!(
        (&st["stage"], &st["position"]),
        (&json!("scenario"), &json!(3))
    );
    w.close().await;
}

#[tokio::test]
async fn a_reload_or_the_same_code_again_resumes_the_same_scenario() {
    if !browser_available() {
        return;
    }
    let w = World::new("resume").await;
    w.enter("E2E-RESUME").await;
    w.click_cell(8, 14).await;
    w.finish(true).await;
    w.reach("Scenario 2 of 12").await;
    w.click_cell(20, 20).await;
    let before = w.click_cell(20, 3).await;
    // Everything but the message, which greets the returning participant.
    let same = |p: &Page| {
        Page {
            message: before.message.clone(),
            ..p.clone()
        } == before
    };
    w.c.refresh().await.unwrap();
    let p = w.wait("the same scenario after a reload", same).await;
    assert!(p.message.contains("Welcome back"), "{p:?}");
    // A participant back on a browser that forgot them types the code again.
    w.c.execute("localStorage.clear();", vec![]).await.unwrap();
    w.enter("E2E-RESUME").await;
    w.wait("the same scenario for the same code", same).await;
    // The sequence goes on where it was: the server accepts the next click as click 3.
    let after = w.click_cell(0, 0).await;
    assert_eq!(after.next_seq, 4);
    assert_eq!(w.server_counts("E2E-RESUME").await, after.counts());
    w.close().await;
}

/// The resume key the page shows after joining.
async fn shown_resume_key(w: &World) -> String {
    let t0 = Instant::now();
    loop {
        let text = w.el("resume-key-shown").await.text().await.unwrap();
        if !text.trim().is_empty() {
            return text.trim().to_string();
        }
        assert!(t0.elapsed() < TIMEOUT, "no resume key shown");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// A second browser that knows the code is refused (and shown nothing of the session) until
/// it gives the resume key; then it continues where the first left off.
#[tokio::test]
async fn a_second_browser_needs_the_resume_key_and_then_resumes() {
    if !browser_available() {
        return;
    }
    let mut w = World::new("second").await;
    w.enter("E2E-TWO").await;
    let key = shown_resume_key(&w).await;
    assert_eq!(key.len(), 19, "{key}");
    let first = w.click_cell(12, 12).await;
    let owner = w.server_state("e2e-two").await;
    let mut other = w.second_browser().await;
    std::mem::swap(&mut w.c, &mut other);
    w.c.goto(&w.base).await.unwrap();
    w.wait("welcome page", |p| p.stage == "welcome").await;
    w.el("code").await.send_keys("e2e-two").await.unwrap();
    w.el("start").await.click().await.unwrap();
    let t0 = Instant::now();
    loop {
        let err = w.el("welcome-error").await.text().await.unwrap();
        if err.contains("already in use") {
            break;
        }
        assert!(t0.elapsed() < TIMEOUT, "no refusal shown: {err:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert_eq!(
        w.page().await.stage,
        "welcome",
        "nothing of the session is shown"
    );
    assert!(
        w.c.get_named_cookie("tidepool_session").await.is_err(),
        "no session was opened"
    );
    let row = w.el("resume-key-row").await;
    assert!(row.is_displayed().await.unwrap(), "the key box is offered");
    w.el("resume-key")
        .await
        .send_keys(&key.to_lowercase())
        .await
        .unwrap();
    w.el("start").await.click().await.unwrap();
    let p = w.wait("the same scenario", |p| p.stage == "scenario").await;
    assert_eq!(p.counts(), first.counts());
    let after = w.click_cell(30, 2).await;
    assert_eq!(w.server_counts("e2e-two").await, after.counts());
    // The first browser still has its own session and sees the second one's click.
    std::mem::swap(&mut w.c, &mut other);
    let now = w.server_state("e2e-two").await;
    assert_eq!(
        now["scenario"]["next_seq"],
        owner["scenario"]["next_seq"].as_i64().unwrap() + 1
    );
    other.close().await.unwrap();
    w.close().await;
}

/// A page on another origin (another port of the same host: the same site, so the browser
/// even sends the SameSite=Strict cookie) posts `no-cors` to the study: nothing changes.
#[tokio::test]
async fn a_cross_origin_no_cors_post_changes_nothing() {
    if !browser_available() {
        return;
    }
    let w = World::new("csrf").await;
    w.enter("E2E-CSRF").await;
    w.click_cell(6, 6).await;
    w.finish(true).await;
    w.reach("Scenario 2 of 12").await;
    let before = w.server_state("e2e-csrf").await;
    let target = format!("{}api/participants/e2e-csrf/finish", w.base);
    let page = format!(
        "<!doctype html><title>evil</title><form id=f method=post action=\"{target}\" \
         enctype=text/plain><input name='{{\"scenario\":2,\"x\":\"' value='\"}}'></form><script>\
         Promise.allSettled([\
           fetch('{target}', {{method:'POST', mode:'no-cors', credentials:'include', \
             headers:{{'Content-Type':'text/plain'}}, body:'{{\"scenario\":2}}'}}),\
           fetch('{target}', {{method:'POST', mode:'no-cors', credentials:'include', \
             headers:{{'Content-Type':'application/json'}}, body:'{{\"scenario\":2}}'}})\
         ]).then(function(){{document.title='sent';}});</script>"
    );
    let evil = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let evil_addr = evil.local_addr().unwrap();
    std::thread::spawn(move || {
        for s in evil.incoming().flatten().take(4) {
            let mut s = s;
            let mut buf = [0u8; 4096];
            let _ = s.read(&mut buf);
            let _ = write!(
                s,
                "HTTP/1.1 200 OK\r\nContent-Type: text/html\r\nContent-Length: {}\r\n\
                 Connection: close\r\n\r\n{page}",
                page.len()
            );
        }
    });
    w.c.goto(&format!("http://{evil_addr}/")).await.unwrap();
    let t0 = Instant::now();
    while w.c.title().await.unwrap() != "sent" {
        assert!(t0.elapsed() < TIMEOUT, "the attack page did not run");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // And a plain form post from that page, the oldest cross-site request there is.
    w.c.execute("document.getElementById('f').submit();", vec![])
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    w.c.goto(&w.base).await.unwrap();
    let after = w.server_state("e2e-csrf").await;
    assert_eq!(
        after["position"], 2,
        "the participant is still on scenario 2"
    );
    assert_eq!(after, before);
    w.close().await;
}

/// The admin logs in with the token in a form; afterwards no address and no page holds it.
#[tokio::test]
async fn after_an_admin_login_the_token_is_in_no_url_and_no_page() {
    if !browser_available() {
        return;
    }
    let w = World::new("admin").await;
    w.enter("E2E-ADMIN").await;
    w.click_cell(3, 3).await;
    w.c.goto(&format!("{}admin", w.base)).await.unwrap();
    w.el("token").await.send_keys(ADMIN_TOKEN).await.unwrap();
    w.el("login").await.click().await.unwrap();
    let t0 = Instant::now();
    while w.c.find(Locator::Id("logout")).await.is_err() {
        assert!(t0.elapsed() < TIMEOUT, "no admin page after the login");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let cookie = w.c.get_named_cookie("tidepool_admin").await.unwrap();
    assert_eq!(cookie.http_only(), Some(true));
    let mut seen = Vec::new();
    let links = w.c.find_all(Locator::Css("a")).await.unwrap();
    let mut hrefs = Vec::new();
    for a in links {
        if let Some(h) = a.attr("href").await.unwrap() {
            hrefs.push(h);
        }
    }
    assert!(
        hrefs.iter().any(|h| h.contains("/admin/replay/")),
        "{hrefs:?}"
    );
    seen.push((
        w.c.current_url().await.unwrap().to_string(),
        w.c.source().await.unwrap(),
    ));
    let replay = hrefs.iter().find(|h| h.contains("/admin/replay/")).unwrap();
    w.c.goto(&format!("{}{}", w.base, replay.trim_start_matches('/')))
        .await
        .unwrap();
    seen.push((
        w.c.current_url().await.unwrap().to_string(),
        w.c.source().await.unwrap(),
    ));
    for (url, html) in &seen {
        assert!(
            !url.contains(ADMIN_TOKEN) && !url.contains("token="),
            "{url}"
        );
        assert!(!html.contains(ADMIN_TOKEN), "{url} shows the token");
    }
    for h in &hrefs {
        assert!(!h.contains(ADMIN_TOKEN) && !h.contains("token="), "{h}");
    }
    // A resume link from the admin page opens the participant's session in another browser.
    w.c.goto(&format!("{}admin", w.base)).await.unwrap();
    w.c.find(Locator::Css("button.resume-link"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    let t0 = Instant::now();
    let link = loop {
        if let Ok(e) = w.c.find(Locator::Css(".resume-url")).await {
            let t = e.text().await.unwrap();
            if t.contains("#code=") {
                break t;
            }
        }
        assert!(t0.elapsed() < TIMEOUT, "no resume link shown");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert!(
        link.starts_with(&w.base) && link.contains("&resume="),
        "{link}"
    );
    let mut other = w.second_browser().await;
    let mut w = w;
    std::mem::swap(&mut w.c, &mut other);
    w.c.goto(&link).await.unwrap();
    // The link only fills in the form: the person checks the code and presses Start.
    w.wait("the welcome page", |p| p.stage == "welcome").await;
    let code = w.el("code").await.prop("value").await.unwrap();
    assert_eq!(code.as_deref(), Some("e2e-admin"));
    w.el("start").await.click().await.unwrap();
    let p = w
        .wait("the participant's scenario", |p| p.stage == "scenario")
        .await;
    assert_eq!(p.next_seq, 2, "{p:?}");
    let url = w.c.current_url().await.unwrap().to_string();
    assert!(
        !url.contains("resume="),
        "the key is removed from the address: {url}"
    );
    std::mem::swap(&mut w.c, &mut other);
    other.close().await.unwrap();
    w.close().await;
}

/// Clicks made faster than the server answers are queued, none dropped; a double-click on a
/// square is one waypoint (the second click would be on the robot's own square).
#[tokio::test]
async fn quick_clicks_are_all_kept_and_a_double_click_is_one_waypoint() {
    if !browser_available() {
        return;
    }
    let w = World::new("queue").await;
    let p = w.enter("E2E-QUEUE").await;
    let grid = w.el("grid").await;
    let (_, _, gw, gh) = grid.rectangle().await.unwrap();
    let (cw, ch) = (gw / p.cols as f64, gh / p.rows as f64);
    // Eight squares, the fifth double-clicked, all in one burst of pointer events.
    let cells = [
        (5, 18),
        (9, 14),
        (13, 18),
        (17, 14),
        (21, 18),
        (25, 14),
        (29, 18),
        (33, 14),
    ];
    let mut mouse = MouseActions::new("mouse".into());
    for (i, &(col, row)) in cells.iter().enumerate() {
        let x = (col as f64 + 0.5) * cw - gw / 2.0;
        let y = ((p.rows - 1 - row) as f64 + 0.5) * ch - gh / 2.0;
        mouse = mouse.then(PointerAction::MoveToElement {
            element: grid.clone(),
            duration: None,
            x,
            y,
        });
        let presses = if i == 4 { 2 } else { 1 };
        for _ in 0..presses {
            mouse = mouse
                .then(PointerAction::Down {
                    button: MOUSE_BUTTON_LEFT,
                })
                .then(PointerAction::Up {
                    button: MOUSE_BUTTON_LEFT,
                });
        }
    }
    w.c.perform_actions(mouse).await.unwrap();
    let done = w
        .wait("every click answered", |p| {
            p.next_seq == cells.len() as i64 + 1
        })
        .await;
    let t0 = Instant::now();
    loop {
        let q = grid.attr("data-queued").await.unwrap();
        if q.as_deref() == Some("0") {
            break;
        }
        assert!(t0.elapsed() < TIMEOUT, "clicks still queued: {q:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let wps = w.server_waypoints("e2e-queue").await;
    assert_eq!(wps, cells, "every click kept once, in order");
    assert_eq!(w.server_counts("e2e-queue").await, done.counts());
    w.close().await;
}

/// A tiny web server on another port that answers every request with `page`; its address.
fn page_server(page: String, requests: usize) -> std::net::SocketAddr {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap();
    std::thread::spawn(move || {
        for mut s in l.incoming().flatten().take(requests) {
            let mut buf = [0u8; 4096];
            let _ = s.read(&mut buf);
            let _ = write!(
                s,
                "HTTP/1.1 200 OK\r\nContent-Type: text/html\r\nContent-Length: {}\r\n\
                 Connection: close\r\n\r\n{page}",
                page.len()
            );
        }
    });
    addr
}

/// A GET with the admin token as a Bearer header, over a bare connection: the JSON body.
fn admin_get(base: &str, path: &str) -> Value {
    let addr = &base["http://".len()..base.len() - 1];
    let mut s = TcpStream::connect(addr).unwrap();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer {ADMIN_TOKEN}\r\n\
         Connection: close\r\n\r\n"
    )
    .unwrap();
    let mut resp = String::new();
    s.read_to_string(&mut resp).unwrap();
    let (head, body) = resp.split_once("\r\n\r\n").unwrap();
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    serde_json::from_str(body).unwrap()
}

/// A Prolific link fills in and locks the code; the ids are stored with the participant;
/// after the survey the page sends them to the completion URL.
#[tokio::test]
async fn a_prolific_link_locks_the_code_and_the_end_goes_to_the_completion_url() {
    if !browser_available() {
        return;
    }
    let done = page_server("<!doctype html><title>completed</title>".into(), 4);
    let completion = format!("http://{done}/complete?cc=C0DE");
    let w = World::with_args("prolific", &["--completion-url".into(), completion.clone()]).await;
    let pid = "5f0c1a2b3c4d5e6f7a8b9c0d";
    w.c.goto(&format!(
        "{}?PROLIFIC_PID={pid}&STUDY_ID=st-1&SESSION_ID=se-2",
        w.base
    ))
    .await
    .unwrap();
    w.wait("welcome page", |p| p.stage == "welcome").await;
    let code = w.el("code").await;
    assert_eq!(code.prop("value").await.unwrap().as_deref(), Some(pid));
    assert_eq!(
        code.prop("readOnly").await.unwrap().as_deref(),
        Some("true")
    );
    w.el("start").await.click().await.unwrap();
    w.reach("Scenario 1 of 12").await;
    for k in 1..=12 {
        w.finish(true).await;
        if k < 12 {
            w.reach(&format!("Scenario {} of 12", k + 1)).await;
        }
    }
    w.wait("the survey", |p| p.stage == "survey").await;
    w.el("survey-strategy")
        .await
        .send_keys("=SUM(1) straight lines")
        .await
        .unwrap();
    w.el("survey-submit").await.click().await.unwrap();
    w.wait("the done page", |p| p.stage == "done").await;
    let href = w.el("completion-link").await.attr("href").await.unwrap();
    assert_eq!(href.as_deref(), Some(completion.as_str()));
    let t0 = Instant::now();
    while w.c.title().await.unwrap() != "completed" {
        assert!(t0.elapsed() < TIMEOUT, "not sent to the completion URL");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(w.c.current_url().await.unwrap().as_str(), completion);
    let all = admin_get(&w.base, "/api/admin/export");
    let p = &all["participants"][0];
    assert_eq!(p["code"], pid);
    assert_eq!(
        p["recruitment"],
        json!({"via": "prolific", "study_id": "st-1", "session_id": "se-2"})
    );
    w.close().await;
}

/// The planner's suggested cell the canvas names in `data-suggestion`, if any.
async fn shown_suggestion(w: &World) -> Option<(i64, i64)> {
    let a = w.el("grid").await.attr("data-suggestion").await.unwrap()?;
    let (c, r) = a.split_once(',').unwrap_or_else(|| panic!("{a:?}"));
    Some((c.parse().unwrap(), r.parse().unwrap()))
}

/// Waits for a suggestion other than `not` (the one already taken).
async fn next_suggestion(w: &World, not: Option<(i64, i64)>) -> (i64, i64) {
    let t0 = Instant::now();
    loop {
        let s = shown_suggestion(w).await;
        if let Some(cell) = s.filter(|&c| Some(c) != not) {
            return cell;
        }
        assert!(t0.elapsed() < TIMEOUT, "no new suggestion (shown: {s:?})");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// The study database as the server left it (read through the library's own store).
fn study_db(w: &World) -> tidepool_study::Store {
    tidepool_study::Store::open(&w.dir.join("study.sqlite")).expect("the study database")
}

/// `serve --study` with the template, two fields and two conditions within participants: the
/// page asks for consent before anything is stored, the first participant meets the
/// unassisted field and then the assisted one (no suggestion, then a suggestion taken and one
/// ignored, each stored with the click), answers the file's survey, and withdrawing removes
/// their clicks while keeping the record that they withdrew.
#[tokio::test]
async fn a_study_file_participant_consents_meets_both_conditions_answers_and_withdraws() {
    if !browser_available() {
        return;
    }
    let all_fields = "fields = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]";
    let template = tidepool_study::study_file::STUDY_TEMPLATE;
    assert!(template.contains(all_fields));
    let study = template.replace(all_fields, "fields = [1, 2]")
        + "\n[[condition]]\nname = \"unassisted\"\n\n\
           [[condition]]\nname = \"assisted\"\nassist = \"variance_rate\"\n";
    let w = World::with_study("study-file", &study).await;

    // Welcome: the consent text and its box; Start without the tick is refused by the page,
    // a join without consent by the server, and neither stores anybody.
    w.c.goto(&w.base).await.unwrap();
    w.wait("welcome page", |p| p.stage == "welcome").await;
    let consent = w.el("consent-box").await.text().await.unwrap();
    assert!(consent.contains("Taking part is voluntary"), "{consent}");
    w.el("code").await.send_keys("E2E-STUDY").await.unwrap();
    w.el("start").await.click().await.unwrap();
    let t0 = Instant::now();
    loop {
        let err = w.el("welcome-error").await.text().await.unwrap();
        if err.contains("tick the box") {
            break;
        }
        assert!(t0.elapsed() < TIMEOUT, "no consent error shown: {err:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let posted = w.c.execute(
        "return fetch('/api/participants', {method: 'POST', headers: {'Content-Type': \
         'application/json'}, body: JSON.stringify({code: 'E2E-STUDY'})}).then(r => r.status);",
        vec![],
    );
    assert_eq!(posted.await.unwrap(), json!(400), "a join without consent");
    assert_eq!(w.page().await.stage, "welcome");
    assert!(
        study_db(&w).participants().unwrap().is_empty(),
        "nothing is stored before consent"
    );
    w.el("consent").await.click().await.unwrap();
    w.el("start").await.click().await.unwrap();

    // Field 1, unassisted: no suggestion, no hint.
    let p = w.reach("Scenario 1 of 2").await;
    assert_eq!((p.cols, p.rows, p.next_seq), (41, 21, 1), "{p:?}");
    assert!(!w.el("assist-hint").await.is_displayed().await.unwrap());
    assert_eq!(shown_suggestion(&w).await, None);
    for (col, row) in [(10, 10), (30, 5)] {
        w.click_cell(col, row).await;
        assert_eq!(shown_suggestion(&w).await, None, "after ({col}, {row})");
    }
    w.finish(true).await;

    // Field 2, assisted: the suggestion taken, then another square than the next one.
    w.reach("Scenario 2 of 2").await;
    let first = next_suggestion(&w, None).await;
    assert!(w.el("assist-hint").await.is_displayed().await.unwrap());
    w.click_cell(first.0, first.1).await;
    let second = next_suggestion(&w, Some(first)).await;
    let other = [(5, 5), (35, 15), (20, 2)]
        .into_iter()
        .find(|&c| c != first && c != second)
        .unwrap();
    w.click_cell(other.0, other.1).await;
    assert_eq!(w.server_waypoints("e2e-study").await, [first, other]);
    w.finish(true).await;

    // The file's survey.
    w.wait("the survey", |p| p.stage == "survey").await;
    w.el("survey-strategy")
        .await
        .send_keys("followed the diamond")
        .await
        .unwrap();
    w.el("survey-background-1").await.click().await.unwrap();
    w.el("survey-years").await.send_keys("7").await.unwrap();
    w.el("survey-submit").await.click().await.unwrap();
    w.wait("the done page", |p| p.stage == "done").await;

    // What the database holds.
    let db = study_db(&w);
    let people = db.participants().unwrap();
    assert_eq!(people.len(), 1, "{people:?}");
    let me = &people[0];
    assert_eq!(me.code, "e2e-study");
    assert!(me.consent_ms.is_some_and(|t| t <= me.created_ms), "{me:?}");
    assert_eq!(me.withdrawn_ms, None);
    let conditions: Vec<(usize, &str)> = me
        .conditions
        .iter()
        .map(|(&k, v)| (k, v.as_str()))
        .collect();
    assert_eq!(conditions, [(1, "unassisted"), (2, "assisted")]);
    let clicks = db.clicks(me.id).unwrap();
    let cell = |c: &tidepool_study::store::ClickRow| (c.cell.col as i64, c.cell.row as i64);
    let on = |s: usize| clicks.iter().filter(move |c| c.scenario == s);
    assert_eq!(on(1).map(cell).collect::<Vec<_>>(), [(10, 10), (30, 5)]);
    assert!(on(1).all(|c| c.suggestion.is_none()), "{clicks:?}");
    let assisted: Vec<_> = on(2).collect();
    assert_eq!(
        assisted.iter().map(|c| cell(c)).collect::<Vec<_>>(),
        [first, other]
    );
    let shown: Vec<_> = assisted
        .iter()
        .map(|c| {
            c.suggestion
                .unwrap_or_else(|| panic!("no suggestion stored: {c:?}"))
        })
        .collect();
    let seen = |s: &tidepool_study::store::Suggestion| (s.col as i64, s.row as i64, s.taken);
    assert_eq!(
        shown.iter().map(seen).collect::<Vec<_>>(),
        [(first.0, first.1, true), (second.0, second.1, false)]
    );
    assert!(shown.iter().all(|s| s.decide_ms >= 0), "{shown:?}");
    let survey = db.survey(me.id).unwrap().expect("the survey is stored");
    assert_eq!(survey.answers["strategy"], "followed the diamond");
    assert_eq!(survey.answers["background"], "oceanography or biology");
    assert_eq!(survey.answers["years"].as_f64(), Some(7.0), "{survey:?}");
    drop(db);

    // Withdrawal from the done page: the page asks, then the data are gone.
    w.c.find(Locator::Css("details.withdraw summary"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    w.el("withdraw").await.click().await.unwrap();
    w.accept_confirm("Withdraw from the study").await;
    w.wait("the withdrawn page", |p| p.stage == "withdrawn")
        .await;
    assert!(w.el("withdrawn-page").await.is_displayed().await.unwrap());
    let db = study_db(&w);
    let me = db.participants().unwrap().remove(0);
    assert!(me.withdrawn_ms.is_some(), "{me:?}");
    assert_eq!(me.withdrawn_by.as_deref(), Some("participant"));
    assert_eq!(db.clicks(me.id).unwrap(), [], "no clicks left");
    assert_eq!(db.finishes(me.id).unwrap(), [], "no finishes left");
    assert_eq!(db.survey(me.id).unwrap(), None, "no survey left");
    drop(db);
    w.close().await;
}

/// The colour the canvas shows at the centre of a square, as `[r, g, b]`.
const PIXEL_AT: &str = r#"
    const g = document.getElementById('grid'), [col, row] = arguments;
    const cols = +g.dataset.cols, rows = +g.dataset.rows;
    const x = Math.floor((col + 0.5) * g.width / cols), y = Math.floor((rows - 1 - row + 0.5) * g.height / rows);
    const d = g.getContext('2d').getImageData(x, y, 1, 1).data;
    return [d[0], d[1], d[2]];"#;

#[tokio::test]
async fn land_is_drawn_a_click_on_it_is_not_sent_and_the_way_goes_round_it() {
    if !browser_available() {
        return;
    }
    // One scenario on the paper's grid with a wall of land at column 20, open at the top.
    let dir = fresh_dir("land");
    crate::common::walled_scenario(&dir.join("scenarios"), |c, _| c as f64 / 2.0);
    let w = World::in_dir(dir, &[]).await;
    let p = w.enter("E2E-LAND").await;
    let land = w.c.execute(
        "return +document.getElementById('grid').dataset.land",
        vec![],
    );
    assert_eq!(land.await.unwrap(), json!(19));
    // Land in sand (#d6c8a8), an unrevealed square of water black.
    let pixel = |c: i64, r: i64| w.c.execute(PIXEL_AT, vec![json!(c), json!(r)]);
    assert_eq!(pixel(20, 5).await.unwrap(), json!([214, 200, 168]));
    assert_eq!(pixel(30, 5).await.unwrap(), json!([0, 0, 0]));
    // A click on land: the page says so and sends nothing.
    w.press_cell(&p, 20, 5).await;
    let said = w
        .wait("the land message", |q| q.message.contains("land"))
        .await;
    assert_eq!(said.counts(), p.counts());
    assert_eq!(w.server_counts("E2E-LAND").await, p.counts());
    // Across the wall from the start (0, 20): the way goes round its top.
    let after = w.click_cell(30, 5).await;
    assert_eq!(w.server_counts("E2E-LAND").await, after.counts());
    let st = w.server_state("E2E-LAND").await;
    let track = st["scenario"]["track"].as_array().unwrap().clone();
    assert!(
        track.iter().any(|c| c["col"] == 20 && c["row"] == 19),
        "{track:?}"
    );
    // The drawn way passes the gap: the centre of (20, 19) is no longer black.
    assert_ne!(pixel(20, 19).await.unwrap(), json!([0, 0, 0]));
    w.close().await;
}
