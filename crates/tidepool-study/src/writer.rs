//! The single writer: all database work of the participant API runs on one thread, and the
//! work that queued up while the previous commit was reaching the disk is committed together
//! (group commit). Each unit runs in its own savepoint, so a refused click rolls back alone,
//! and every unit is answered only after the commit that holds it returned: one fsync for
//! many participants, and still no answer before its click is durable.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::{Duration, Instant};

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
    /// write-ahead log is folded into the database and truncated ([`crate::store::erase_wal`]), so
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

/// How often the writer tries again to empty the log while a reader holds it.
const ERASE_RETRY: Duration = Duration::from_millis(200);

/// The answers of deletions, held until the write-ahead log no longer has the deleted bytes;
/// and whether the log must be emptied (a deletion committed, or a log left by a killed
/// server that opening could not empty).
struct Erasure {
    held: Vec<Pending>,
    owed: bool,
    next_try: Instant,
}

impl Erasure {
    /// Holds the answer of a committed deletion until the log is empty, trying at once.
    fn hold(&mut self, p: Pending) {
        self.held.push(p);
        self.owed = true;
        self.next_try = Instant::now();
    }

    /// Tries to empty the log now if it is owed and due; on success delivers the held
    /// answers. Never waits for a reader: the writer goes on, and tries again later.
    fn attempt(&mut self, store: &Store, now: Instant) {
        if !self.owed || now < self.next_try {
            return;
        }
        match crate::store::erase_wal(&store.lock(), Duration::ZERO) {
            Ok(()) => {
                self.owed = false;
                for p in self.held.drain(..) {
                    (p.deliver)(None);
                }
            }
            Err(e) => {
                tracing::debug!("a reader holds the write-ahead log; emptying it later: {e}");
                self.next_try = now + ERASE_RETRY;
            }
        }
    }
}

fn run(config: &StudyConfig, store: &Store, board: &crate::assist::Board, rx: &Receiver<Job>) {
    let mut missions = Missions::default();
    let mut erasure = Erasure {
        held: Vec::new(),
        owed: true,
        next_try: Instant::now(),
    };
    erasure.attempt(store, Instant::now());
    loop {
        let first = if erasure.owed {
            let wait = erasure.next_try.saturating_duration_since(Instant::now());
            match rx.recv_timeout(wait) {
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
            erasure.attempt(store, Instant::now());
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
        if failed.is_some() {
            missions.clear();
        }
        let answers = match pending {
            Ok(p) | Err((_, p)) => p,
        };
        for p in answers {
            if p.ok && p.erase && failed.is_none() {
                // Answered once the log no longer holds what this unit deleted.
                erasure.hold(p);
            } else {
                (p.deliver)(failed.clone());
            }
        }
        erasure.attempt(store, Instant::now());
    }
    // Stopping: one last try, waiting for readers as long as the busy timeout allows; the
    // held deletions are committed either way, and the next open empties the log.
    if erasure.owed {
        let r = crate::store::erase_wal(&store.lock(), crate::store::BUSY_TIMEOUT);
        if let Err(e) = &r {
            tracing::warn!("deleted data remain in the write-ahead log until the next start: {e}");
        }
        for p in erasure.held.drain(..) {
            (p.deliver)(r.as_ref().err().map(|e| e.to_string()));
        }
    }
}

type Answers = Vec<Pending>;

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

    /// A study of one flat field on the paper's grid.
    fn one_field_config() -> Arc<StudyConfig> {
        let field = tidepool_core::Field::new(
            tidepool_core::Grid::paper(),
            vec![1.0; tidepool_core::Grid::paper().len()],
        )
        .unwrap();
        let scenarios = vec![crate::StudyScenario { id: 1, field }];
        Arc::new(StudyConfig::new(scenarios, "writer-test-token"))
    }

    fn join(code: &str) -> JoinRequest {
        JoinRequest {
            code: code.into(),
            ..JoinRequest::default()
        }
    }

    /// Units queued behind a held lock share one batch; the refused one rolls back alone.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_refused_unit_rolls_back_alone_in_its_batch() {
        let config = one_field_config();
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

    /// A deletion while a reader holds the log (an export, a backup) is answered only once
    /// the log is empty, and the writer does not wait meanwhile: another unit committed
    /// after it is answered first.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_deletion_is_answered_when_the_log_is_empty_and_others_go_on_meanwhile() {
        let dir = std::env::temp_dir().join(format!("tidepool-erase-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.sqlite");
        let config = one_field_config();
        let store = Arc::new(Store::open(&path).unwrap());
        let writer = Arc::new(Writer::start(config, store, Default::default()).unwrap());
        for code in ["a", "b"] {
            writer
                .run(move |u| session::join(u.config, u.conn, &join(code), None, 1).map(|_| ()))
                .await
                .unwrap();
        }
        // A reader in the middle of a snapshot that reads from the log.
        let reader = rusqlite::Connection::open(&path).unwrap();
        reader.execute_batch("BEGIN").unwrap();
        let n: i64 = reader
            .query_row("SELECT COUNT(*) FROM participants", [], |r| r.get(0))
            .unwrap();
        assert_eq!(n, 2);
        let w = writer.clone();
        let deletion = tokio::spawn(async move {
            w.run_erasing(|u| {
                let p = crate::store::participant_by_code(u.conn, "a")?.unwrap();
                session::remove(u.conn, &p, "admin", 2)
            })
            .await
        });
        // Another unit, queued after the deletion, is committed and answered.
        tokio::time::sleep(Duration::from_millis(50)).await;
        let joined = writer
            .run(|u| session::join(u.config, u.conn, &join("c"), None, 3).map(|_| ()))
            .await;
        assert!(joined.is_ok(), "{joined:?}");
        assert!(
            !deletion.is_finished(),
            "answered while the reader held the log"
        );
        let wal = dir.join("s.sqlite-wal");
        assert!(std::fs::metadata(&wal).unwrap().len() > 0);
        reader.execute_batch("COMMIT").unwrap();
        drop(reader);
        let answered = tokio::time::timeout(Duration::from_secs(30), deletion).await;
        assert!(answered.unwrap().unwrap().is_ok());
        assert_eq!(std::fs::metadata(&wal).map_or(0, |m| m.len()), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
