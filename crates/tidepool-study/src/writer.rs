//! The single writer: all database work of the participant API runs on one thread, and the
//! work that queued up while the previous commit was reaching the disk is committed together
//! (group commit). Each unit runs in its own savepoint, so a refused click rolls back alone,
//! and every unit is answered only after the commit that holds it returned: one fsync for
//! many participants, and still no answer before its click is durable.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::Duration;

use rusqlite::{Connection, TransactionBehavior};

use crate::StudyConfig;
use crate::error::{Result, StudyError};
use crate::session::Missions;
use crate::store::Store;

/// Most units committed together; bounds the latency of the first one in a batch.
const MAX_BATCH: usize = 256;

/// What a unit of work sees: the configuration, the connection (inside the batch's
/// transaction, in the unit's savepoint) and the mission cache.
pub struct Unit<'a> {
    /// The study configuration.
    pub config: &'a StudyConfig,
    /// The connection; statements run in the batch transaction.
    pub conn: &'a Connection,
    /// Missions of open scenarios.
    pub missions: &'a mut Missions,
    /// The suggestions shown to assisted participants.
    pub board: &'a crate::assist::Board,
}

/// The answer of one unit, held until its batch is committed.
struct Pending {
    ok: bool,
    /// The unit deleted a person's data: the write-ahead log is emptied before answering.
    erase: bool,
    deliver: Box<dyn FnOnce(Option<String>) + Send>,
}

type Job = Box<dyn FnOnce(&mut Unit<'_>) -> Pending + Send>;

/// The handle of the writer thread; dropping the last one stops it after its queue.
#[derive(Debug)]
pub(crate) struct Writer {
    jobs: Sender<Job>,
}

impl Writer {
    /// Starts the writer thread over `store`.
    pub(crate) fn start(
        config: Arc<StudyConfig>,
        store: Arc<Store>,
        board: Arc<crate::assist::Board>,
    ) -> Result<Writer> {
        let (jobs, rx) = channel::<Job>();
        std::thread::Builder::new()
            .name("tidepool-writer".into())
            .spawn(move || run(&config, &store, &board, &rx))
            .map_err(|e| StudyError::Task(format!("starting the database writer: {e}")))?;
        Ok(Writer { jobs })
    }

    /// Runs `f` on the writer thread and answers once its changes are committed.
    pub(crate) async fn run<T, F>(&self, f: F) -> Result<T>
    where
        T: Send + 'static,
        F: FnOnce(&mut Unit<'_>) -> Result<T> + Send + 'static,
    {
        self.submit(false, f).await
    }

    /// Like [`Writer::run`] for work that deletes a person's data: after the commit the
    /// write-ahead log is folded into the database and truncated ([`store::erase_wal`]), so
    /// the answer comes when no file holds the deleted bytes any more.
    pub(crate) async fn run_erasing<T, F>(&self, f: F) -> Result<T>
    where
        T: Send + 'static,
        F: FnOnce(&mut Unit<'_>) -> Result<T> + Send + 'static,
    {
        self.submit(true, f).await
    }

    async fn submit<T, F>(&self, erase: bool, f: F) -> Result<T>
    where
        T: Send + 'static,
        F: FnOnce(&mut Unit<'_>) -> Result<T> + Send + 'static,
    {
        let (tx, rx) = tokio::sync::oneshot::channel::<Result<T>>();
        let job: Job = Box::new(move |unit| {
            let r = catch_unwind(AssertUnwindSafe(|| f(unit)))
                .unwrap_or_else(|_| Err(StudyError::Task("database work panicked".into())));
            Pending {
                ok: r.is_ok(),
                erase,
                deliver: Box::new(move |failed| {
                    let r = match failed {
                        Some(msg) if r.is_ok() => Err(StudyError::Task(msg)),
                        _ => r,
                    };
                    let _ = tx.send(r);
                }),
            }
        });
        self.jobs
            .send(job)
            .map_err(|_| StudyError::Task("the database writer has stopped".into()))?;
        rx.await
            .map_err(|_| StudyError::Task("the database writer dropped a request".into()))?
    }
}

/// How long the writer waits for new work while an emptying of the log is still owed.
const ERASE_RETRY: Duration = Duration::from_secs(1);

fn run(config: &StudyConfig, store: &Store, board: &crate::assist::Board, rx: &Receiver<Job>) {
    let mut missions = Missions::default();
    // True while a deletion is committed but the log could not be emptied yet (a reader held
    // it past the busy timeout): retried after every batch and every second until it works.
    let mut erase_owed = false;
    loop {
        let first = if erase_owed {
            match rx.recv_timeout(ERASE_RETRY) {
                Ok(j) => Some(j),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => break,
            }
        } else {
            match rx.recv() {
                Ok(j) => Some(j),
                Err(_) => break,
            }
        };
        let Some(first) = first else {
            erase_owed = !try_erase(store);
            continue;
        };
        let mut batch = vec![first];
        while batch.len() < MAX_BATCH {
            match rx.try_recv() {
                Ok(j) => batch.push(j),
                Err(_) => break,
            }
        }
        let mut conn = store.lock();
        let pending = commit_batch(config, &mut conn, &mut missions, board, batch);
        drop(conn);
        let failed = match &pending {
            Ok(_) => None,
            Err((msg, _)) => Some(msg.clone()),
        };
        if let Ok(answers) = &pending {
            erase_owed |= answers.iter().any(|p| p.ok && p.erase);
        }
        if erase_owed {
            erase_owed = !try_erase(store);
        }
        if failed.is_some() {
            missions.clear();
        }
        let answers = match pending {
            Ok(p) | Err((_, p)) => p,
        };
        for p in answers {
            (p.deliver)(failed.clone());
        }
    }
}

type Answers = Vec<Pending>;

/// Empties the write-ahead log after a deletion; false (logged) when a reader still held it.
fn try_erase(store: &Store) -> bool {
    match crate::store::erase_wal(&store.lock()) {
        Ok(()) => true,
        Err(e) => {
            tracing::warn!("deleted data are still in the write-ahead log, retrying: {e}");
            false
        }
    }
}

/// Runs `batch` in one transaction, each job in a savepoint; the answers, and the reason the
/// commit failed, if it did (then every successful job is answered with that failure).
fn commit_batch(
    config: &StudyConfig,
    conn: &mut Connection,
    missions: &mut Missions,
    board: &crate::assist::Board,
    batch: Vec<Job>,
) -> std::result::Result<Answers, (String, Answers)> {
    let mut answers = Vec::with_capacity(batch.len());
    let mut tx = match conn.transaction_with_behavior(TransactionBehavior::Immediate) {
        Ok(tx) => tx,
        // Dropped jobs answer their callers with an error (their channels close).
        Err(e) => return Err((format!("opening a transaction: {e}"), Vec::new())),
    };
    let mut broken: Option<String> = None;
    for job in batch {
        let sp = match tx.savepoint() {
            Ok(sp) => sp,
            Err(e) => {
                broken = Some(format!("opening a savepoint: {e}"));
                continue;
            }
        };
        let mut unit = Unit {
            config,
            conn: &sp,
            missions,
            board,
        };
        let p = job(&mut unit);
        if p.ok {
            if let Err(e) = sp.commit() {
                broken = Some(format!("releasing a savepoint: {e}"));
            }
        } else {
            // Dropping the savepoint rolls back what the refused unit did.
            drop(sp);
        }
        answers.push(p);
    }
    if let Some(msg) = broken {
        return Err((msg, answers));
    }
    match tx.commit() {
        Ok(()) => Ok(answers),
        Err(e) => Err((format!("committing: {e}"), answers)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{self, JoinRequest};
    use std::time::Duration;

    fn join(code: &str) -> JoinRequest {
        JoinRequest {
            code: code.into(),
            ..JoinRequest::default()
        }
    }

    /// Units queued behind a held lock share one batch; the refused one rolls back alone.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_refused_unit_rolls_back_alone_in_its_batch() {
        let field = tidepool_core::Field::new(
            tidepool_core::Grid::paper(),
            vec![1.0; tidepool_core::Grid::paper().len()],
        )
        .unwrap();
        let scenarios = vec![crate::StudyScenario { id: 1, field }];
        let config = Arc::new(StudyConfig::new(scenarios, "writer-test-token"));
        let store = Arc::new(Store::open_in_memory().unwrap());
        let writer = Arc::new(Writer::start(config, store.clone(), Default::default()).unwrap());
        let guard = store.lock();
        let mut tasks = Vec::new();
        for (code, refuse) in [("a", false), ("b", true), ("c", false), ("d", true)] {
            let w = writer.clone();
            tasks.push(tokio::spawn(async move {
                w.run(move |u| {
                    session::join(u.config, u.conn, &join(code), None, 1)?;
                    if refuse {
                        return Err(crate::error::bad(format!("{code} refused")));
                    }
                    Ok(code)
                })
                .await
            }));
        }
        // Blocking on purpose: the units are queued by the runtime's workers meanwhile.
        std::thread::sleep(Duration::from_millis(100));
        drop(guard);
        let mut answers = Vec::new();
        for t in tasks {
            answers.push(t.await.unwrap().map_err(|e| e.to_string()));
        }
        assert_eq!(
            answers,
            vec![
                Ok("a"),
                Err("b refused".to_string()),
                Ok("c"),
                Err("d refused".to_string())
            ]
        );
        // The tasks may reach the queue in any order; which units were kept is what counts.
        let mut codes: Vec<String> = store
            .participants()
            .unwrap()
            .into_iter()
            .map(|p| p.code)
            .collect();
        codes.sort();
        assert_eq!(codes, ["a", "c"]);
    }

    /// A panicking unit is an error for its caller, and the writer goes on.
    #[tokio::test]
    async fn a_panicking_unit_does_not_stop_the_writer() {
        let config = Arc::new(StudyConfig::new(Vec::new(), "writer-test-token"));
        let store = Arc::new(Store::open_in_memory().unwrap());
        let writer = Writer::start(config, store, Default::default()).unwrap();
        let r: Result<()> = writer.run(|_| panic!("boom")).await;
        assert!(r.unwrap_err().to_string().contains("panicked"));
        let n: i64 = writer
            .run(|u| {
                Ok(u.conn
                    .query_row("SELECT COUNT(*) FROM participants", [], |r| r.get(0))?)
            })
            .await
            .unwrap();
        assert_eq!(n, 0);
    }
}
