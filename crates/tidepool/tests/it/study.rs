//! End-to-end tests of `tidepool serve` as a real process: a participant's clicks survive
//! SIGKILL (nothing lost, nothing doubled), and exported runs score with `evaluate`.

use crate::common::*;

use std::fs;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::Command;

/// One HTTP/1.1 request with `Connection: close`, as the study's page sends it (JSON, its
/// own Origin) with the cookie in `jar`, which a `Set-Cookie` answer replaces; status and body.
fn http_in(jar: &mut String, addr: &str, method: &str, path: &str, body: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nOrigin: http://{addr}\r\n\
         Content-Type: application/json\r\nCookie: {jar}\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut resp = String::new();
    s.read_to_string(&mut resp).unwrap();
    let status = resp
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let (head, body) = resp.split_once("\r\n\r\n").unwrap_or((&resp, ""));
    if let Some(c) = head
        .lines()
        .find_map(|l| l.strip_prefix("set-cookie: "))
        .and_then(|v| v.split(';').next())
    {
        *jar = c.to_string();
    }
    (status, body.to_string())
}

thread_local! {
    /// The cookie of the one participant a test plays.
    static JAR: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

/// [`http_in`] with this thread's participant cookie.
fn http(addr: &str, method: &str, path: &str, body: &str) -> (u16, String) {
    JAR.with(|j| http_in(&mut j.borrow_mut(), addr, method, path, body))
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

fn click(addr: &str, scenario: usize, seq: usize, col: usize, row: usize) -> (u16, String) {
    let body = format!(r#"{{"scenario":{scenario},"seq":{seq},"col":{col},"row":{row}}}"#);
    http(addr, "POST", "/api/participants/P01/clicks", &body)
}

#[test]
fn clicks_survive_sigkill_and_exported_runs_score_as_the_same_samples_do() {
    let d = tmp("crash");
    let (db, scen) = (d.join("study.sqlite"), d.join("scenarios"));
    let (mut server, addr) = serve(&db, &scen);
    let (st, _) = http(&addr, "POST", "/api/participants", r#"{"code":"P01"}"#);
    assert_eq!(st, 200);
    // Half a session: scenario 1 to the end of its budget, scenario 2 a few clicks.
    let zigzag = [
        (40, 20),
        (40, 15),
        (0, 15),
        (0, 10),
        (40, 10),
        (40, 5),
        (0, 5),
        (0, 0),
        (40, 0),
    ];
    let mut seq = 0;
    for &(c, r) in &zigzag {
        seq += 1;
        let (st, body) = click(&addr, 1, seq, c, r);
        if st != 200 {
            assert!(
                json(&body)["error"].as_str().unwrap().contains("budget"),
                "{body}"
            );
            break;
        }
    }
    let (st, _) = http(
        &addr,
        "POST",
        "/api/participants/P01/finish",
        r#"{"scenario":1}"#,
    );
    assert_eq!(st, 200);
    assert_eq!(click(&addr, 2, 1, 20, 20).0, 200);
    let answered = click(&addr, 2, 2, 20, 0);
    assert_eq!(answered.0, 200);
    let before = json(&http(&addr, "GET", "/api/participants/P01", "").1);

    server.kill().unwrap(); // SIGKILL: no shutdown, no flush.
    server.wait().unwrap();
    let (mut server, addr) = serve(&db, &scen);
    let after = json(&http(&addr, "GET", "/api/participants/P01", "").1);
    assert_eq!(before, after, "state after restart differs");
    assert_eq!(after["position"], 2);
    // The last click retried after the crash is answered from the store, not applied again.
    assert_eq!(click(&addr, 2, 2, 20, 0), answered);
    let again = json(&http(&addr, "GET", "/api/participants/P01", "").1);
    assert_eq!(again["scenario"]["samples"], after["scenario"]["samples"]);
    server.kill().unwrap();
    server.wait().unwrap();

    // Export, then score the human's runs next to a robot's with `evaluate`.
    let export = d.join("export");
    ok(&[
        "export",
        "--db",
        db.to_str().unwrap(),
        "--scenarios",
        scen.to_str().unwrap(),
        "--out",
        export.to_str().unwrap(),
    ]);
    let samples = fs::read_to_string(export.join("p01/scenario_01_samples.csv")).unwrap();
    assert_eq!(samples.lines().count(), 191, "190 samples and the header");
    // The same samples as a plain sample-file folder, read as a robot's (--samples-kind).
    let as_robot = d.join("runs").join("same_samples");
    fs::create_dir_all(&as_robot).unwrap();
    for k in ["01", "02"] {
        let name = format!("scenario_{k}_samples.csv");
        fs::copy(export.join("p01").join(&name), as_robot.join(&name)).unwrap();
    }
    let out = ok(&[
        "evaluate",
        "--scenarios",
        scen.to_str().unwrap(),
        "--runs",
        export.to_str().unwrap(),
        d.join("runs").to_str().unwrap(),
        "--samples-kind",
        "robot",
        "--no-over-time",
        "--out",
        d.join("eval").to_str().unwrap(),
    ]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("human"), "{table}");
    let scores = json(&fs::read_to_string(d.join("eval/scores.json")).unwrap());
    let rows = scores.as_array().unwrap();
    let human: Vec<_> = rows.iter().filter(|s| s["kind"] == "human").collect();
    assert_eq!(human.len(), 2, "scenarios 1 and 2 of P01");
    assert!(human.iter().all(|s| s["who"] == "p01"));
    // A person's run is scored exactly as the same samples are when they are a robot's:
    // every reconstruction's RMSE and fit, bit for bit.
    assert!(
        rows.iter()
            .any(|s| s["who"] == "same_samples" && s["kind"] == "robot")
    );
    for h in &human {
        let twin = rows
            .iter()
            .find(|s| s["who"] == "same_samples" && s["scenario"] == h["scenario"])
            .unwrap_or_else(|| panic!("no sample-file twin of {h}"));
        assert_eq!(twin["samples"], h["samples"]);
        assert_eq!(twin["scores"], h["scores"], "scenario {}", h["scenario"]);
    }
}

#[test]
fn loadtest_counts_no_lost_or_doubled_clicks() {
    let d = tmp("load");
    let (db, scen) = (d.join("study.sqlite"), d.join("scenarios"));
    let (mut server, addr) = serve(&db, &scen);
    let out = ok(&[
        "loadtest",
        "--addr",
        &addr,
        "--db",
        db.to_str().unwrap(),
        "--participants",
        "8",
        "--scenarios",
        "1",
    ]);
    server.kill().unwrap();
    server.wait().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("0 lost, 0 doubled"), "{text}");
    let refused = Command::new(env!("CARGO_BIN_EXE_tidepool"))
        .args(["loadtest", "--addr", "10.1.2.3:80"])
        .output()
        .unwrap();
    assert!(!refused.status.success());
}

/// `loadtest --assisted` against a study with an assisted condition: suggestions come back,
/// their latency and the stored planner time are reported, and no click is lost.
#[test]
fn loadtest_assisted_reports_suggestion_latency_and_loses_no_click() {
    let d = tmp("load-assisted");
    let study = d.join("study.toml");
    let text = template_study("[1, 2]", &[("assisted", Some("entropy"))]);
    std::fs::write(&study, text).unwrap();
    let db = d.join("study.sqlite");
    let (mut server, addr) = serve_study(&db, &study);
    let out = tidepool(&[
        "loadtest",
        "--addr",
        &addr,
        "--db",
        db.to_str().unwrap(),
        "--participants",
        "4",
        "--scenarios",
        "1",
        "--click-rate",
        "10",
        "--assisted",
    ]);
    server.kill().unwrap();
    server.wait().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("0 lost, 0 doubled"), "{text}");
    assert!(text.contains("suggested clicks, latency ms:"), "{text}");
    assert!(text.contains("planner time per suggestion"), "{text}");
    // The late planner times are a subset of all of them, so never more clicks.
    let counts: Vec<usize> = text
        .lines()
        .skip_while(|l| !l.starts_with("planner time per suggestion"))
        .take(2)
        .map(|l| {
            let at = l.rfind(": ").expect("a count") + 2;
            match l[at..].split(' ').next().unwrap() {
                "none" => 0,
                n => n.parse().expect("a number"),
            }
        })
        .collect();
    assert_eq!(counts.len(), 2, "{text}");
    assert!(counts[1] <= counts[0], "{text}");
    // Without an assisted condition, --assisted says so and fails.
    let db2 = d.join("plain.sqlite");
    let (mut server, addr) = serve(&db2, &d.join("sc"));
    let out = tidepool(&[
        "loadtest",
        "--addr",
        &addr,
        "--db",
        db2.to_str().unwrap(),
        "--participants",
        "2",
        "--scenarios",
        "1",
        "--assisted",
    ]);
    server.kill().unwrap();
    server.wait().unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no click was answered with a suggestion")
    );
}

/// The database and its write-ahead and shared-memory files, as raw bytes (what `strings`
/// or a disk image would show).
fn raw_store(db: &std::path::Path) -> Vec<u8> {
    let mut bytes = fs::read(db).unwrap();
    for ext in ["-wal", "-shm"] {
        let mut p = db.as_os_str().to_owned();
        p.push(ext);
        if let Ok(b) = fs::read(std::path::PathBuf::from(p)) {
            bytes.extend(b);
        }
    }
    bytes
}

fn holds(hay: &[u8], needle: &str) -> bool {
    hay.windows(needle.len()).any(|w| w == needle.as_bytes())
}

/// Joins `code` with `name`, clicks `cell` on scenario 1, finishes all 12 fields and answers
/// the survey with texts made from `tag`: what the store must hold of them, and their cookie.
fn take_part(
    addr: &str,
    code: &str,
    name: &str,
    cell: (usize, usize),
    tag: &str,
) -> (Vec<String>, String) {
    let mut jar = String::new();
    let join = format!(r#"{{"code":"{code}","name":"{name}"}}"#);
    assert_eq!(
        http_in(&mut jar, addr, "POST", "/api/participants", &join).0,
        200
    );
    let body = format!(
        r#"{{"scenario":1,"seq":1,"col":{},"row":{}}}"#,
        cell.0, cell.1
    );
    let (st, answer) = http_in(
        &mut jar,
        addr,
        "POST",
        &format!("/api/participants/{code}/clicks"),
        &body,
    );
    assert_eq!(st, 200, "{answer}");
    // The store keeps the revealed cells as the answer's JSON array (same serialiser); a
    // short one, so that the row sits whole in one page (a long one spills to an overflow
    // page and would not be found as one run of bytes).
    let revealed = serde_json::to_string(&json(&answer)["revealed"]).unwrap();
    assert!(revealed.len() > 40, "{revealed}");
    for k in 1..=12 {
        let f = format!(r#"{{"scenario":{k}}}"#);
        let (st, b) = http_in(
            &mut jar,
            addr,
            "POST",
            &format!("/api/participants/{code}/finish"),
            &f,
        );
        assert_eq!(st, 200, "finish {k}: {b}");
    }
    let answers = [
        format!("spiralled in from the {tag} kelp bed"),
        format!("only near the {tag} reef edge"),
        format!("followed the {tag} turquoise gradient"),
    ];
    let survey = serde_json::json!({"answers": {
        "strategy": answers[0], "changed": answers[1],
        "strategies": {"chosen": ["other"], "other": answers[2]},
    }});
    let (st, b) = http_in(
        &mut jar,
        addr,
        "POST",
        &format!("/api/participants/{code}/survey"),
        &survey.to_string(),
    );
    assert_eq!(st, 200, "{b}");
    let mut needles = vec![name.to_string(), revealed];
    needles.extend(answers);
    (needles, jar)
}

/// The issue's check, on a real server and its files: after a participant withdraws and
/// after an admin deletes another, neither the database nor its log holds a byte of their
/// name, answers or revealed values, while the server runs and after it is killed. Before,
/// the same bytes are found there (so the search can see them).
#[test]
fn withdrawn_and_deleted_people_leave_no_bytes_in_the_database_or_its_log() {
    let d = tmp("erase");
    let (db, scen) = (d.join("study.sqlite"), d.join("scenarios"));
    let (mut server, addr) = serve(&db, &scen);
    let (gone, mut jar) = take_part(&addr, "wd01", "Zebediah Quillfeather", (8, 20), "wd01");
    let bytes = raw_store(&db);
    for n in &gone {
        assert!(
            holds(&bytes, n),
            "the store should hold {n:?} before the withdrawal"
        );
    }
    let (st, b) = http_in(
        &mut jar,
        &addr,
        "POST",
        "/api/participants/wd01/withdraw",
        r#"{"confirm":true}"#,
    );
    assert_eq!(
        (st, json(&b)["stage"].as_str()),
        (200, Some("withdrawn")),
        "{b}"
    );
    let bytes = raw_store(&db);
    for n in &gone {
        assert!(
            !holds(&bytes, n),
            "{n:?} is still on disk after the withdrawal"
        );
    }

    let (deleted, _) = take_part(&addr, "del02", "Ottoline Brackenbury", (0, 12), "del02");
    let bytes = raw_store(&db);
    for n in &deleted {
        assert!(
            holds(&bytes, n),
            "the store should hold {n:?} before the deletion"
        );
    }
    let mut s = TcpStream::connect(&addr).unwrap();
    let body = r#"{"confirm":true}"#;
    write!(
        s,
        "POST /api/admin/participants/del02/delete HTTP/1.1\r\nHost: {addr}\r\n\
         Origin: http://{addr}\r\nAuthorization: Bearer test-token-123456\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut resp = String::new();
    s.read_to_string(&mut resp).unwrap();
    assert!(resp.starts_with("HTTP/1.1 200"), "{resp}");
    let bytes = raw_store(&db);
    for n in gone.iter().chain(&deleted) {
        assert!(
            !holds(&bytes, n),
            "{n:?} is still on disk after the deletion"
        );
    }
    // A later participant's clicks and a stop without shutdown bring nothing back.
    take_part(&addr, "p03", "Someone Else", (10, 0), "p03");
    server.kill().unwrap();
    server.wait().unwrap();
    let bytes = raw_store(&db);
    for n in gone.iter().chain(&deleted) {
        assert!(
            !holds(&bytes, n),
            "{n:?} is on disk after the server stopped"
        );
    }
}

/// A participant who finished a field without clicking: `evaluate` and `report` score the
/// same runs and leave out the same empty run, listed with its reason, instead of failing.
#[test]
fn evaluate_and_report_leave_out_the_same_unscorable_runs() {
    let d = tmp("skipped");
    let (db, scen) = (d.join("study.sqlite"), d.join("scenarios"));
    let (mut server, addr) = serve(&db, &scen);
    let mut jar = String::new();
    assert_eq!(
        http_in(
            &mut jar,
            &addr,
            "POST",
            "/api/participants",
            r#"{"code":"sk01"}"#
        )
        .0,
        200
    );
    let click = r#"{"scenario":1,"seq":1,"col":40,"row":0}"#;
    assert_eq!(
        http_in(
            &mut jar,
            &addr,
            "POST",
            "/api/participants/sk01/clicks",
            click
        )
        .0,
        200
    );
    for k in 1..=2 {
        let f = format!(r#"{{"scenario":{k}}}"#);
        assert_eq!(
            http_in(&mut jar, &addr, "POST", "/api/participants/sk01/finish", &f).0,
            200
        );
    }
    server.kill().unwrap();
    server.wait().unwrap();
    let export = d.join("export");
    ok(&[
        "export",
        "--db",
        s(&db),
        "--scenarios",
        s(&scen),
        "--out",
        s(&export),
    ]);
    let eval = d.join("eval");
    let out = ok(&[
        "evaluate",
        "--scenarios",
        s(&scen),
        "--runs",
        s(&export),
        "--no-over-time",
        "--out",
        s(&eval),
    ]);
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("1 left out"), "{said}");
    let report = d.join("report");
    ok(&[
        "report",
        "--scenarios",
        s(&scen),
        "--runs",
        s(&export),
        "--no-over-time",
        "--out",
        s(&report),
    ]);
    let excluded = fs::read_to_string(eval.join("excluded_runs.csv")).unwrap();
    assert_eq!(
        excluded,
        fs::read_to_string(report.join("tables/excluded_runs.csv")).unwrap()
    );
    let rows: Vec<&str> = excluded.lines().collect();
    assert_eq!(rows.len(), 2, "{excluded}");
    assert!(rows[1].starts_with("sk01,human,2,0,"), "{excluded}");
    let scored = |p: &std::path::Path| -> Vec<(String, u64)> {
        let v = json(&fs::read_to_string(p).unwrap());
        let mut runs: Vec<(String, u64)> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                (
                    r["who"].as_str().unwrap().to_string(),
                    r["scenario"].as_u64().unwrap(),
                )
            })
            .collect();
        runs.sort();
        runs
    };
    assert_eq!(scored(&eval.join("scores.json")), [("sk01".to_string(), 1)]);
    assert_eq!(
        fs::read_to_string(eval.join("runs.csv")).unwrap(),
        fs::read_to_string(report.join("tables/runs.csv")).unwrap()
    );
}
