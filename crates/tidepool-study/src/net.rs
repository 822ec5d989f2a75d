//! The listening side of the study server: a connection cap, deadlines for slow clients
//! (header read, TLS handshake, idle keep-alive), HTTPS by rustls when given a certificate,
//! and a graceful stop on Ctrl-C or SIGTERM.

use std::collections::HashMap;
use std::net::IpAddr;
use std::path::Path;
use std::pin::pin;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::Router;
use axum::extract::ConnectInfo;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use rustls_pki_types::pem::PemObject as _;
use rustls_pki_types::{CertificateDer, PrivateKeyDer};
use tokio::io::{AsyncRead, AsyncWrite};
use tokio::net::TcpListener;
use tokio::sync::Semaphore;
use tower::ServiceExt as _;

use crate::error::{Result, StudyError};

/// How connections are accepted and how long a slow client may hold one.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Most connections open at once; more wait in the kernel's backlog.
    pub max_connections: usize,
    /// Most connections one address may hold at once (`None`: no such cap, as behind a
    /// proxy, where every connection comes from the proxy); more are closed at once.
    pub max_per_address: Option<usize>,
    /// A request's headers must arrive within this time of the connection opening or of the
    /// previous answer (hyper's header-read timeout, which also bounds keep-alive idling).
    pub header_timeout: Duration,
    /// A TLS handshake must finish within this time.
    pub handshake_timeout: Duration,
    /// A connection is asked to close (after its current request) once this old, so no
    /// client keeps a slot for ever by sending a request every few seconds.
    pub max_connection_age: Duration,
    /// HTTPS, when set.
    pub tls: Option<Arc<rustls::ServerConfig>>,
}

impl Default for ServeOptions {
    fn default() -> Self {
        ServeOptions {
            max_connections: 4096,
            max_per_address: Some(256),
            header_timeout: Duration::from_secs(10),
            handshake_timeout: Duration::from_secs(10),
            max_connection_age: Duration::from_secs(600),
            tls: None,
        }
    }
}

/// Open connections per address, for [`ServeOptions::max_per_address`].
#[derive(Debug, Default)]
struct PerAddress {
    open: Mutex<HashMap<IpAddr, usize>>,
}

/// One connection counted against its address; uncounted when dropped.
struct AddressSlot {
    table: Arc<PerAddress>,
    ip: IpAddr,
}

impl PerAddress {
    fn take(table: &Arc<PerAddress>, ip: IpAddr, max: usize) -> Option<AddressSlot> {
        let mut open = table.open.lock().unwrap_or_else(|e| e.into_inner());
        let n = open.entry(ip).or_insert(0);
        if *n >= max {
            return None;
        }
        *n += 1;
        Some(AddressSlot {
            table: table.clone(),
            ip,
        })
    }
}

impl Drop for AddressSlot {
    fn drop(&mut self) {
        let mut open = self.table.open.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = open.get_mut(&self.ip) {
            *n -= 1;
            if *n == 0 {
                open.remove(&self.ip);
            }
        }
    }
}

/// A rustls server configuration from PEM files: the certificate chain and its private key.
pub fn tls_config(cert: &Path, key: &Path) -> Result<Arc<rustls::ServerConfig>> {
    let pem = |path: &Path, e: rustls_pki_types::pem::Error| {
        StudyError::Config(format!("{}: not a readable PEM file: {e}", path.display()))
    };
    let certs: Vec<CertificateDer<'static>> = CertificateDer::pem_file_iter(cert)
        .map_err(|e| pem(cert, e))?
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| pem(cert, e))?;
    if certs.is_empty() {
        return Err(StudyError::Config(format!(
            "{}: no certificate in the file",
            cert.display()
        )));
    }
    let key_der = PrivateKeyDer::from_pem_file(key).map_err(|e| pem(key, e))?;
    // ring, not aws-lc-rs: aws-lc-rs needs cmake and minutes of C build on these machines.
    // ring lacks the post-quantum key exchange, hence the deprecation note.
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let mut config = rustls::ServerConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| StudyError::Config(format!("TLS: {e}")))?
        .with_no_client_auth()
        .with_single_cert(certs, key_der)
        .map_err(|e| {
            StudyError::Config(format!(
                "{} and {}: the key does not fit the certificate: {e}",
                cert.display(),
                key.display()
            ))
        })?;
    config.alpn_protocols = vec![b"http/1.1".to_vec()];
    Ok(Arc::new(config))
}

/// Serves `app` on `listener` until `stop` completes, then lets open requests finish (up to
/// 10 s). Each request carries its peer address as [`ConnectInfo`].
pub async fn serve_app(
    listener: TcpListener,
    app: Router,
    options: ServeOptions,
    stop: impl std::future::Future<Output = ()>,
) -> std::io::Result<()> {
    let max = options.max_connections.clamp(1, Semaphore::MAX_PERMITS);
    let permits = Arc::new(Semaphore::new(max));
    let per_address = Arc::new(PerAddress::default());
    let (stopping, stop_rx) = tokio::sync::watch::channel(false);
    let tls = options.tls.clone().map(tokio_rustls::TlsAcceptor::from);
    let mut stop = pin!(stop);
    loop {
        let permit = tokio::select! {
            p = permits.clone().acquire_owned() => match p {
                Ok(p) => p,
                Err(_) => break,
            },
            () = &mut stop => break,
        };
        let (stream, peer) = tokio::select! {
            r = listener.accept() => match r {
                Ok(x) => x,
                Err(e) => {
                    // Out of file descriptors, say: wait a moment instead of spinning.
                    tracing::warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            () = &mut stop => break,
        };
        let slot = match options.max_per_address {
            Some(n) => match PerAddress::take(&per_address, peer.ip(), n) {
                Some(slot) => Some(slot),
                None => continue, // dropping the stream closes it
            },
            None => None,
        };
        let _ = stream.set_nodelay(true);
        let conn = Conn {
            app: app.clone(),
            peer,
            options: options.clone(),
            stop: stop_rx.clone(),
        };
        let tls = tls.clone();
        tokio::spawn(async move {
            let _held = (permit, slot);
            match tls {
                None => conn.serve(TokioIo::new(stream)).await,
                Some(acceptor) => {
                    let handshake = conn.options.handshake_timeout;
                    if let Ok(Ok(stream)) =
                        tokio::time::timeout(handshake, acceptor.accept(stream)).await
                    {
                        conn.serve(TokioIo::new(stream)).await;
                    }
                }
            }
        });
    }
    drop(listener);
    let _ = stopping.send(true);
    // Every connection holds a permit until it ends: all of them back means all closed.
    let all = u32::try_from(max).unwrap_or(u32::MAX);
    let _ = tokio::time::timeout(Duration::from_secs(10), permits.acquire_many(all)).await;
    Ok(())
}

/// What one connection needs.
struct Conn {
    app: Router,
    peer: std::net::SocketAddr,
    options: ServeOptions,
    stop: tokio::sync::watch::Receiver<bool>,
}

impl Conn {
    /// HTTP/1.1 with keep-alive and the header-read deadline, the peer address in every
    /// request's extensions; closed gracefully (after the current request) when the server
    /// stops or the connection reaches its maximum age.
    async fn serve<I>(mut self, io: TokioIo<I>)
    where
        I: AsyncRead + AsyncWrite + Unpin + Send + 'static,
    {
        let peer = self.peer;
        let service = self
            .app
            .map_request(move |req: hyper::Request<hyper::body::Incoming>| {
                let mut req = req.map(axum::body::Body::new);
                req.extensions_mut().insert(ConnectInfo(peer));
                req
            });
        let conn = hyper::server::conn::http1::Builder::new()
            .timer(TokioTimer::new())
            .header_read_timeout(self.options.header_timeout)
            .keep_alive(true)
            .serve_connection(io, TowerToHyperService::new(service));
        let mut conn = pin!(conn);
        let stopped = async {
            while !*self.stop.borrow_and_update() {
                if self.stop.changed().await.is_err() {
                    break;
                }
            }
        };
        // A client that vanishes or times out is not an error worth a log line.
        tokio::select! {
            _ = conn.as_mut() => return,
            () = tokio::time::sleep(self.options.max_connection_age) => {},
            () = stopped => {},
        }
        conn.as_mut().graceful_shutdown();
        let _ = tokio::time::timeout(Duration::from_secs(10), conn).await;
    }
}

/// Completes on Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        // If the handler cannot be installed, run until killed rather than stop at once.
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = term => {},
    }
}

/// Raises the soft limit on open files towards the hard one, so that `max_connections`
/// sockets (plus the database and some slack) fit. Returns the limit and the number wanted
/// when it is still too low.
pub fn raise_file_limit(max_connections: usize) -> Option<(u64, u64)> {
    let want = max_connections as u64 + 256;
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: plain system calls with a valid pointer to a local struct.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) != 0 {
            return None;
        }
        if lim.rlim_cur < want {
            lim.rlim_cur = want.min(lim.rlim_max);
            libc::setrlimit(libc::RLIMIT_NOFILE, &lim);
        }
    }
    (lim.rlim_cur < want).then_some((lim.rlim_cur, want))
}
