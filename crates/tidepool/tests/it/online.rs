//! End-to-end tests of `tidepool serve` as it faces the internet (issue 8): slow and
//! half-sent requests are cut off while others are served, HTTPS with `Secure` cookies, and a
//! backup taken mid-session that exports the same runs as the live database.

use crate::common::*;

use std::fs;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A connection to `addr` from the loopback address `from` (any 127.x.y.z is this machine).
fn connect_from(from: [u8; 4], addr: &str) -> TcpStream {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let sock = tokio::net::TcpSocket::new_v4().unwrap();
        sock.bind(std::net::SocketAddr::from((from, 0))).unwrap();
        let s = sock
            .connect(addr.parse().unwrap())
            .await
            .unwrap()
            .into_std()
            .unwrap();
        // tokio's sockets are non-blocking; these tests read and write blocking.
        s.set_nonblocking(false).unwrap();
        s
    })
}

/// Raises this process's open-file limit, so it can hold a thousand sockets.
fn raise_file_limit(want: u64) {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: plain system calls on a local struct.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) == 0 && lim.rlim_cur < want {
            lim.rlim_cur = want.min(lim.rlim_max);
            libc::setrlimit(libc::RLIMIT_NOFILE, &lim);
        }
    }
}

/// A complete request as the page sends it, on a fresh connection: status, head and body.
fn request(
    addr: &str,
    method: &str,
    path: &str,
    cookie: &str,
    body: &str,
) -> (u16, String, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nOrigin: http://{addr}\r\n\
         Content-Type: application/json\r\nCookie: {cookie}\r\nContent-Length: {}\r\n\
         Connection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut resp = String::new();
    s.read_to_string(&mut resp).unwrap();
    split_response(&resp)
}

fn split_response(resp: &str) -> (u16, String, String) {
    let (head, body) = resp.split_once("\r\n\r\n").unwrap_or((resp, ""));
    let status = head
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (status, head.to_string(), body.to_string())
}

/// The `name=value` of the session cookie an answer sets.
fn session_cookie(head: &str) -> String {
    head.lines()
        .find_map(|l| l.strip_prefix("set-cookie: "))
        .and_then(|v| v.split(';').next())
        .unwrap_or_else(|| panic!("no cookie set: {head}"))
        .to_string()
}

/// Reads until the server closes the connection (or 30 s pass); the time that took and what
/// it sent.
fn wait_closed(s: &mut TcpStream) -> (Duration, String) {
    let t0 = Instant::now();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => got.extend_from_slice(&buf[..n]),
        }
    }
    (t0.elapsed(), String::from_utf8_lossy(&got).into_owned())
}

#[test]
fn half_sent_requests_are_closed_within_the_timeout_while_others_are_served() {
    raise_file_limit(4096);
    let d = tmp("slow");
    let (mut server, addr) = serve(&d.join("study.sqlite"), &d.join("scenarios"));
    // Partial headers; a body shorter than its Content-Length; a finished request, then idle.
    let mut partial = TcpStream::connect(&addr).unwrap();
    partial
        .write_all(b"GET / HTTP/1.1\r\nHost: x\r\nX-Slow: ")
        .unwrap();
    let mut short_body = TcpStream::connect(&addr).unwrap();
    write!(
        short_body,
        "POST /api/participants HTTP/1.1\r\nHost: {addr}\r\nOrigin: http://{addr}\r\n\
         Content-Type: application/json\r\nContent-Length: 100\r\n\r\n{{\"co"
    )
    .unwrap();
    let mut idle = TcpStream::connect(&addr).unwrap();
    write!(idle, "GET /api/study HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    // A thousand more connections that send half a request line and then nothing, from ten
    // addresses (each under the per-address cap of 256).
    let held: Vec<TcpStream> = (0..1000)
        .map(|i| {
            let mut s = connect_from([127, 3, 0, (i % 10) as u8 + 1], &addr);
            s.write_all(b"GET /ass").unwrap();
            s
        })
        .collect();
    // One address that opens more than its 256 connections gets the rest closed at once.
    let mut greedy: Vec<TcpStream> = (0..266)
        .map(|_| connect_from([127, 4, 0, 1], &addr))
        .collect();
    let closed = |s: &mut TcpStream, wait: u64| {
        s.set_read_timeout(Some(Duration::from_millis(wait)))
            .unwrap();
        matches!(s.read(&mut [0u8; 8]), Ok(0))
    };
    let over: Vec<bool> = greedy[256..].iter_mut().map(|s| closed(s, 1000)).collect();
    assert!(
        over.iter().all(|&c| c),
        "connections over the cap of 256 are closed: {over:?}"
    );
    let under: Vec<bool> = greedy[246..256].iter_mut().map(|s| closed(s, 50)).collect();
    assert!(
        under.iter().all(|&c| !c),
        "connections under the cap stay open: {under:?}"
    );
    // Meanwhile a normal participant is answered at once.
    let t0 = Instant::now();
    let (st, head, body) = request(&addr, "POST", "/api/participants", "", r#"{"code":"P01"}"#);
    let took = t0.elapsed();
    assert_eq!(st, 200, "{head}\n{body}");
    assert!(
        took < Duration::from_secs(1),
        "a normal join took {took:?} while 1000 half-open connections were held"
    );
    let cookie = session_cookie(&head);
    let (st, _, body) = request(&addr, "GET", "/api/participants/p01", &cookie, "");
    assert_eq!(st, 200, "{body}");
    // Each slow client is cut off after about 10 s (hyper's header-read timeout, the request
    // timeout, and the same header-read timeout while a kept-alive connection idles).
    let limit = Duration::from_secs(14);
    let (t, got) = wait_closed(&mut partial);
    assert!(
        t < limit && got.is_empty(),
        "partial headers: closed after {t:?}, got {got:?}"
    );
    let (t, got) = wait_closed(&mut short_body);
    assert!(t < limit, "short body: closed after {t:?}");
    assert!(
        got.starts_with("HTTP/1.1 408"),
        "short body answered {got:?}"
    );
    let (t, got) = wait_closed(&mut idle);
    assert!(t < limit, "idle keep-alive: closed after {t:?}");
    assert!(
        got.starts_with("HTTP/1.1 200"),
        "the idle connection's request was answered"
    );
    let mut still_open = 0;
    for mut s in held {
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut b = [0u8; 64];
        if !matches!(s.read(&mut b), Ok(0)) {
            still_open += 1;
        }
    }
    assert_eq!(
        still_open, 0,
        "half-open connections left open after the timeout"
    );
    server.kill().unwrap();
    server.wait().unwrap();
}

#[test]
fn https_with_a_certificate_sets_secure_cookies_and_hsts() {
    let d = tmp("tls");
    let ck = rcgen::generate_simple_self_signed(vec!["localhost".to_string()]).unwrap();
    let (cert, key) = (d.join("cert.pem"), d.join("key.pem"));
    fs::write(&cert, ck.cert.pem()).unwrap();
    fs::write(&key, ck.key_pair.serialize_pem()).unwrap();
    let (tls_cert, tls_key) = (Path::new("--tls-cert"), Path::new("--tls-key"));
    let extra = [tls_cert, cert.as_path(), tls_key, key.as_path()];
    let (db, scen) = (d.join("study.sqlite"), d.join("scenarios"));
    let (mut server, addr) = serve_with(&db, &scen, &extra, "https");
    let mut roots = rustls::RootCertStore::empty();
    roots.add(ck.cert.der().clone()).unwrap();
    #[allow(deprecated)] // ring, as the server: see tidepool_study::net
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .unwrap()
        .with_root_certificates(roots)
        .with_no_client_auth();
    let name = rustls_pki_types::ServerName::try_from("localhost").unwrap();
    let conn = rustls::ClientConnection::new(Arc::new(config), name).unwrap();
    let tcp = TcpStream::connect(&addr).unwrap();
    let mut tls = rustls::StreamOwned::new(conn, tcp);
    let body = r#"{"code":"P01"}"#;
    write!(
        tls,
        "POST /api/participants HTTP/1.1\r\nHost: localhost\r\nOrigin: https://localhost\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut resp = Vec::new();
    // A TLS peer may close without close_notify after Connection: close; what was read counts.
    let _ = tls.read_to_end(&mut resp);
    let (st, head, body) = split_response(&String::from_utf8_lossy(&resp));
    assert_eq!(st, 200, "{head}\n{body}");
    let set = head
        .lines()
        .find(|l| l.starts_with("set-cookie: tidepool_session="))
        .unwrap_or_else(|| panic!("{head}"));
    assert!(
        set.contains("; Secure") && set.contains("HttpOnly"),
        "{set}"
    );
    assert!(
        head.contains("strict-transport-security: max-age="),
        "{head}"
    );
    // Plain HTTP on the TLS port gets no answer a browser would take.
    let (st, _, _) = {
        let mut s = TcpStream::connect(&addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(15))).unwrap();
        s.write_all(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
        let mut r = Vec::new();
        let _ = s.read_to_end(&mut r);
        split_response(&String::from_utf8_lossy(&r))
    };
    assert_ne!(st, 200);
    server.kill().unwrap();
    server.wait().unwrap();
}

/// The files of an export folder, by relative path.
fn export_files(dir: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.push((rel, fs::read_to_string(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_backup_taken_mid_session_exports_the_same_runs() {
    let d = tmp("backup");
    let (db, scen) = (d.join("study.sqlite"), d.join("scenarios"));
    let (mut server, addr) = serve(&db, &scen);
    let (st, head, _) = request(&addr, "POST", "/api/participants", "", r#"{"code":"P01"}"#);
    assert_eq!(st, 200);
    let cookie = session_cookie(&head);
    let click = |seq: usize, col: usize, row: usize| {
        let body = format!(r#"{{"scenario":1,"seq":{seq},"col":{col},"row":{row}}}"#);
        let (st, _, b) = request(
            &addr,
            "POST",
            "/api/participants/p01/clicks",
            &cookie,
            &body,
        );
        assert_eq!(st, 200, "{b}");
    };
    click(1, 40, 20);
    click(2, 40, 10);
    let backup = d.join("backup.sqlite");
    ok(&["backup", "--db", s(&db), "--out", s(&backup)]);
    // The server goes on; a second backup to the same file is refused, not overwritten.
    click(3, 0, 10);
    let again = tidepool(&["backup", "--db", s(&db), "--out", s(&backup)]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("already exists"));
    // The backup restores to a database that exports the runs as they were when it was taken.
    let live_before = d.join("live-export");
    let restored = d.join("restored.sqlite");
    fs::copy(&backup, &restored).unwrap();
    ok(&[
        "export",
        "--db",
        s(&restored),
        "--scenarios",
        s(&scen),
        "--out",
        s(&d.join("from-backup")),
    ]);
    server.kill().unwrap();
    server.wait().unwrap();
    ok(&[
        "export",
        "--db",
        s(&db),
        "--scenarios",
        s(&scen),
        "--out",
        s(&live_before),
    ]);
    let from_backup = export_files(&d.join("from-backup"));
    let run = from_backup
        .iter()
        .find(|(p, _)| p.ends_with("scenario_01_run.json"))
        .expect("the backup holds the run");
    let rec: serde_json::Value = serde_json::from_str(&run.1).unwrap();
    assert_eq!(
        rec["waypoints"].as_array().unwrap().len(),
        2,
        "two clicks when it was taken"
    );
    let live = export_files(&live_before);
    let live_run = live.iter().find(|(p, _)| p == &run.0).unwrap();
    let live_rec: serde_json::Value = serde_json::from_str(&live_run.1).unwrap();
    assert_eq!(live_rec["waypoints"].as_array().unwrap().len(), 3);
    assert_eq!(
        live_rec["waypoints"].as_array().unwrap()[..2],
        rec["waypoints"].as_array().unwrap()[..],
        "the backup is the live run up to the moment it was taken"
    );
    // Same participants, same files.
    let names = |v: &[(String, String)]| v.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&from_backup), names(&live));
}
