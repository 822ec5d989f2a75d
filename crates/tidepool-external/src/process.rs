//! [`ExecPlanner`]: a planner in a child process, spoken to over the
//! [`protocol`](crate::protocol).

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::Duration;

use tidepool_core::path::MissionView;
use tidepool_core::planner::{Decision, Planner};
use tidepool_core::record::ExternalPlanner;
use tidepool_core::rng::Rng;
use tidepool_core::{Error, Result};

use crate::protocol::{FromPlanner, PROTOCOL, ToPlanner, View};

/// Lines of the planner's standard error kept to quote when it fails.
const STDERR_LINES: usize = 8;

/// A planner run as `sh -c 'exec CMD'`, started at its first decision and stopped when
/// dropped (its standard input closed, then killed).
pub struct ExecPlanner {
    command: String,
    /// `exec:CMD` or `py:MODULE:CLASS`, the name in records and errors.
    name: String,
    /// What the run record says started it: the command line, or the `py:` name.
    started_by: String,
    timeout: Duration,
    running: Option<Running>,
    /// What the planner said of itself in its hello: name, version, options.
    hello: Option<Hello>,
}

/// A planner's hello, as it gave it.
#[derive(Debug, Clone, Default)]
struct Hello {
    name: Option<String>,
    version: Option<String>,
    options: Option<serde_json::Value>,
}

struct Running {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<std::io::Result<String>>,
    stderr: Arc<Mutex<VecDeque<String>>>,
}

impl ExecPlanner {
    /// The planner that `command` (a shell command line) starts, allowed `timeout` per
    /// answer.
    pub fn new(command: &str, timeout: Duration) -> ExecPlanner {
        ExecPlanner {
            command: command.to_string(),
            name: format!("exec:{command}"),
            started_by: command.to_string(),
            timeout,
            running: None,
            hello: None,
        }
    }

    /// The Python class `class` (`MODULE:CLASS`) with keyword `options` (a JSON object's
    /// text, or empty), served over the protocol by `python -m tidepool.serve` under the
    /// interpreter `python`, named `py:MODULE:CLASS` in records and errors.
    pub fn python(python: &str, class: &str, options: &str, timeout: Duration) -> ExecPlanner {
        let name = format!("py:{class}{options}");
        let mut command = format!("{} -m tidepool.serve {}", quote(python), quote(class));
        if !options.is_empty() {
            command = format!("{command} {}", quote(options));
        }
        ExecPlanner {
            command,
            started_by: name.clone(),
            name,
            timeout,
            running: None,
            hello: None,
        }
    }

    fn fail(&self, message: impl Into<String>) -> Error {
        let mut message = message.into();
        if let Some(r) = &self.running {
            let said: Vec<String> = r
                .stderr
                .lock()
                .map(|l| l.iter().cloned().collect())
                .unwrap_or_default();
            if !said.is_empty() {
                message = format!("{message}; its standard error ended: {}", said.join(" | "));
            }
        }
        Error::ExternalPlanner {
            planner: self.name.clone(),
            message,
        }
    }

    fn start(&mut self) -> Result<()> {
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(format!("exec {}", self.command))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| self.fail(format!("cannot start it: {e}")))?;
        let stdin = child.stdin.take().expect("piped");
        let stdout = child.stdout.take().expect("piped");
        let stderr = child.stderr.take().expect("piped");
        let (tx, lines) = channel();
        thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let kept = Arc::new(Mutex::new(VecDeque::new()));
        let sink = Arc::clone(&kept);
        thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(|l| l.ok()) {
                let mut k = sink.lock().expect("stderr lines");
                if k.len() == STDERR_LINES {
                    k.pop_front();
                }
                k.push_back(line);
            }
        });
        self.running = Some(Running {
            child,
            stdin,
            lines,
            stderr: kept,
        });
        match self.ask(&ToPlanner::Hello { protocol: PROTOCOL }, "hello")? {
            FromPlanner::Hello {
                name,
                version,
                options,
            } => {
                self.hello = Some(Hello {
                    name,
                    version,
                    options,
                });
                Ok(())
            }
            other => Err(self.fail(format!("answered the hello with {other:?}"))),
        }
    }

    /// Writes `message` and reads one answer within the timeout.
    fn ask(&mut self, message: &ToPlanner, what: &str) -> Result<FromPlanner> {
        let line = serde_json::to_string(message).expect("the protocol's messages serialise");
        let r = self.running.as_mut().expect("started");
        if writeln!(r.stdin, "{line}")
            .and_then(|_| r.stdin.flush())
            .is_err()
        {
            let status = exit_status(&mut r.child);
            return Err(self.fail(format!("ended before the {what} ({status})")));
        }
        let got = r.lines.recv_timeout(self.timeout);
        let text = match got {
            Ok(Ok(text)) => text,
            Ok(Err(e)) => return Err(self.fail(format!("its output could not be read: {e}"))),
            Err(RecvTimeoutError::Timeout) => {
                let _ = r.child.kill();
                return Err(self.fail(format!(
                    "no answer to the {what} within {:.1} s (stopped)",
                    self.timeout.as_secs_f64()
                )));
            }
            Err(RecvTimeoutError::Disconnected) => {
                let status = exit_status(&mut r.child);
                return Err(self.fail(format!("ended without answering the {what} ({status})")));
            }
        };
        serde_json::from_str(&text).map_err(|e| {
            let shown: String = text.chars().take(120).collect();
            self.fail(format!(
                "answered the {what} with {shown:?}, not a protocol message ({e})"
            ))
        })
    }
}

impl Planner for ExecPlanner {
    fn name(&self) -> &str {
        &self.name
    }

    fn external(&self) -> Option<ExternalPlanner> {
        let said = self.hello.clone().unwrap_or_default();
        Some(ExternalPlanner {
            command: self.started_by.clone(),
            name: said.name,
            version: said.version,
            options: said.options,
        })
    }

    fn next_waypoint(&mut self, view: &MissionView<'_>, _rng: &mut Rng) -> Result<Decision> {
        if self.running.is_none() {
            self.start()?;
        }
        match self.ask(&ToPlanner::View(View::of(view)), "view")? {
            FromPlanner::Waypoint { col, row } => {
                let wide = |i: usize| i64::try_from(i).unwrap_or(i64::MAX);
                let cell = view
                    .check_choice(wide(col), wide(row))
                    .map_err(|why| self.fail(why))?;
                Ok(Decision::plain(cell))
            }
            FromPlanner::Error { message } => Err(self.fail(format!("gave up: {message}"))),
            other @ FromPlanner::Hello { .. } => {
                Err(self.fail(format!("answered a view with {other:?}")))
            }
        }
    }
}

/// `s` as one word of a POSIX shell command line, single-quoted.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// How a child that closed its output ended, waiting for it up to half a second (then
/// stopping it), so that its last standard error lines are in as well.
fn exit_status(child: &mut Child) -> String {
    for _ in 0..100 {
        if let Ok(Some(status)) = child.try_wait() {
            thread::sleep(Duration::from_millis(20));
            return status.to_string();
        }
        thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    "still running after closing its output; stopped".into()
}

impl Drop for ExecPlanner {
    fn drop(&mut self) {
        if let Some(mut r) = self.running.take() {
            drop(r.stdin);
            // A planner that ends on end of input is waited for briefly; else stopped.
            for _ in 0..20 {
                if matches!(r.child.try_wait(), Ok(Some(_))) {
                    return;
                }
                thread::sleep(Duration::from_millis(5));
            }
            let _ = r.child.kill();
            let _ = r.child.wait();
        }
    }
}
