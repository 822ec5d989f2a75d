//! What every request passes before a handler sees it: the same-origin rule for anything that
//! changes state (CSRF), per-address rate limits, and the client's address (the socket's, or a
//! trusted proxy's `X-Forwarded-For`).

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};
use std::num::NonZeroU32;
use std::sync::atomic::{AtomicU64, Ordering};

use axum::extract::{ConnectInfo, Request, State};
use axum::http::header::{CONTENT_TYPE, HOST, ORIGIN};
use axum::http::{HeaderMap, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use governor::clock::{Clock as _, DefaultClock};
use governor::{DefaultKeyedRateLimiter, Quota, RateLimiter};

use crate::AppState;
use crate::config::{Access, Limits};
use crate::error::{Result, StudyError, forbidden};

/// The per-address limiters: joins (and admin logins), and all other participant requests.
#[derive(Debug)]
pub struct RateLimits {
    joins: DefaultKeyedRateLimiter<IpAddr>,
    requests: DefaultKeyedRateLimiter<IpAddr>,
    checks: AtomicU64,
}

fn nz(n: u32) -> NonZeroU32 {
    NonZeroU32::new(n).unwrap_or(NonZeroU32::MIN)
}

impl RateLimits {
    /// Limiters for `limits` (each zero is taken as one).
    pub fn new(limits: &Limits) -> RateLimits {
        let joins =
            Quota::per_minute(nz(limits.joins_per_minute)).allow_burst(nz(limits.join_burst));
        let requests =
            Quota::per_second(nz(limits.requests_per_second)).allow_burst(nz(limits.request_burst));
        RateLimits {
            joins: RateLimiter::keyed(joins),
            requests: RateLimiter::keyed(requests),
            checks: AtomicU64::new(0),
        }
    }

    fn check(&self, which: &DefaultKeyedRateLimiter<IpAddr>, ip: IpAddr) -> Result<()> {
        // Forget addresses whose allowance is full again, now and then, so memory stays bounded.
        if self.checks.fetch_add(1, Ordering::Relaxed) % 4096 == 4095 {
            for l in [&self.joins, &self.requests] {
                l.retain_recent();
                l.shrink_to_fit();
            }
        }
        which.check_key(&ip).map_err(|not_until| {
            let wait = not_until.wait_time_from(DefaultClock::default().now());
            StudyError::TooManyRequests {
                retry_after_s: wait.as_secs() + 1,
            }
        })
    }
}

/// The address a request is counted against: the peer's, or with `behind_proxy` the last
/// `X-Forwarded-For` entry (the one the proxy itself added). IPv6 addresses count by /64, the
/// block one host usually holds. Without either (a test calling the router directly), one
/// shared placeholder address.
pub fn client_ip(req: &Request, behind_proxy: bool) -> IpAddr {
    let forwarded = behind_proxy
        .then(|| {
            req.headers()
                .get_all("x-forwarded-for")
                .iter()
                .filter_map(|v| v.to_str().ok())
                .flat_map(|v| v.split(','))
                .next_back()
                .and_then(|s| s.trim().parse::<IpAddr>().ok())
        })
        .flatten();
    let peer = req
        .extensions()
        .get::<ConnectInfo<SocketAddr>>()
        .map(|c| c.0.ip());
    match forwarded.or(peer) {
        Some(IpAddr::V6(v6)) => match v6.to_ipv4_mapped() {
            Some(v4) => IpAddr::V4(v4),
            None => {
                let s = v6.segments();
                IpAddr::V6(Ipv6Addr::new(s[0], s[1], s[2], s[3], 0, 0, 0, 0))
            }
        },
        Some(ip) => ip,
        None => IpAddr::V4(Ipv4Addr::UNSPECIFIED),
    }
}

/// Runs `req` if its address has allowance left in `which` (joins when true), else 429.
async fn limited(state: &AppState, joins: bool, req: Request, next: Next) -> Response {
    let ip = client_ip(&req, state.config().access.behind_proxy);
    let l = state.limits();
    let which = if joins { &l.joins } else { &l.requests };
    match l.check(which, ip) {
        Ok(()) => next.run(req).await,
        Err(e) => e.into_response(),
    }
}

/// Limits joins and admin logins per address.
pub async fn limit_joins(State(state): State<AppState>, req: Request, next: Next) -> Response {
    limited(&state, true, req, next).await
}

/// Counts every admin request that carries `Authorization` against the join (and login)
/// allowance of its address, so the admin token cannot be guessed at speed through the API.
pub async fn limit_bearer(State(state): State<AppState>, req: Request, next: Next) -> Response {
    if req
        .headers()
        .contains_key(axum::http::header::AUTHORIZATION)
    {
        return limited(&state, true, req, next).await;
    }
    next.run(req).await
}

/// Limits the other participant requests per address.
pub async fn limit_requests(State(state): State<AppState>, req: Request, next: Next) -> Response {
    limited(&state, false, req, next).await
}

/// The origin the study is reached at: the configured public URL, or the request's own host
/// with the scheme it came by.
pub(crate) fn own_origin(access: &Access, headers: &HeaderMap) -> Option<String> {
    if let Some(u) = &access.public_url {
        return Some(u.to_ascii_lowercase());
    }
    let host = headers.get(HOST)?.to_str().ok()?;
    let proto = headers
        .get("x-forwarded-proto")
        .and_then(|v| v.to_str().ok())
        .filter(|_| access.behind_proxy);
    let scheme = if access.tls || proto == Some("https") {
        "https"
    } else {
        "http"
    };
    Some(format!("{scheme}://{}", host.to_ascii_lowercase()))
}

/// The host part of a `Host` header or URL authority, lower case, without port or brackets
/// (`[::1]:80` gives `::1`).
fn host_name(authority: &str) -> String {
    let a = authority.trim().to_ascii_lowercase();
    if let Some(rest) = a.strip_prefix('[') {
        return rest.split(']').next().unwrap_or("").to_string();
    }
    match a.rsplit_once(':') {
        Some((h, port)) if port.bytes().all(|b| b.is_ascii_digit()) => h.to_string(),
        _ => a,
    }
}

/// The DNS-rebinding rule: a request's host (its `Host` header, and the authority of an
/// absolute-form target) must be a name the server knows: an IP address (a rebinding page
/// has a domain name, never an address), `localhost`, the public URL's host or one of
/// [`Access::hosts`]. A request naming no host at all (no browser sends one) passes.
pub fn check_host(access: &Access, headers: &HeaderMap, uri: &axum::http::Uri) -> Result<()> {
    let header = headers
        .get(HOST)
        .map(|v| v.to_str().unwrap_or("\u{fffd}").to_string());
    let target = uri.authority().map(|a| a.as_str().to_string());
    for name in header.iter().chain(target.iter()).map(|h| host_name(h)) {
        if !is_known_host(access, &name) {
            return Err(StudyError::Http {
                status: StatusCode::MISDIRECTED_REQUEST,
                message: format!(
                    "this server does not answer to the host name {:?}: reach it by its \
                     address, localhost, or a name it was configured with",
                    name.chars().take(64).collect::<String>()
                ),
            });
        }
    }
    Ok(())
}

/// True for an IP address, `localhost`, the public URL's host and [`Access::hosts`].
fn is_known_host(access: &Access, name: &str) -> bool {
    let public = access
        .public_url
        .as_deref()
        .and_then(|u| u.split_once("://"))
        .map(|(_, rest)| host_name(rest.split(['/', '?', '#']).next().unwrap_or("")));
    name.parse::<IpAddr>().is_ok()
        || name == "localhost"
        || public.as_deref() == Some(name)
        || access.hosts.iter().any(|h| host_name(h) == name)
}

/// The same-origin rule for requests that change state: JSON only (a form or a `text/plain`
/// body, which another site may send without a preflight, is refused) and an `Origin` equal to
/// the study's own, or `Sec-Fetch-Site: same-origin` from a browser that sends no `Origin`.
pub fn check_same_origin(access: &Access, method: &Method, headers: &HeaderMap) -> Result<()> {
    if matches!(*method, Method::GET | Method::HEAD) {
        return Ok(());
    }
    let json = headers
        .get(CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .is_some_and(|m| m.trim().eq_ignore_ascii_case("application/json"));
    if !json {
        return Err(StudyError::Http {
            status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
            message: "requests that change anything must be sent as Content-Type: application/json"
                .into(),
        });
    }
    match headers.get(ORIGIN).map(|v| v.to_str().unwrap_or("")) {
        Some(origin) => {
            let own = own_origin(access, headers);
            if own.is_some_and(|own| own == origin.to_ascii_lowercase()) {
                Ok(())
            } else {
                Err(forbidden(
                    "cross-origin request refused: this study accepts changes only from its own pages",
                ))
            }
        }
        None => {
            let site = headers.get("sec-fetch-site").and_then(|v| v.to_str().ok());
            if site == Some("same-origin") {
                Ok(())
            } else {
                Err(forbidden(
                    "request refused: it carries no Origin header (send the study's own origin)",
                ))
            }
        }
    }
}

/// Middleware form of [`check_host`], for every request.
pub async fn known_host(State(state): State<AppState>, req: Request, next: Next) -> Response {
    match check_host(&state.config().access, req.headers(), req.uri()) {
        Ok(()) => next.run(req).await,
        Err(e) => e.into_response(),
    }
}

/// Middleware form of [`check_same_origin`], for requests that reached a handler's method (a
/// method the route lacks is answered 405 with `Allow` before this runs).
pub async fn same_origin(State(state): State<AppState>, req: Request, next: Next) -> Response {
    match check_same_origin(&state.config().access, req.method(), req.headers()) {
        Ok(()) => next.run(req).await,
        Err(e) => e.into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn headers(pairs: &[(&'static str, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.insert(*k, v.parse().unwrap());
        }
        h
    }

    #[test]
    fn only_same_origin_json_may_change_state() {
        let a = Access::default();
        let post = Method::POST;
        let ok = headers(&[
            ("host", "study.test:8080"),
            ("origin", "http://study.test:8080"),
            ("content-type", "application/json; charset=utf-8"),
        ]);
        assert!(check_same_origin(&a, &post, &ok).is_ok());
        assert!(check_same_origin(&a, &Method::GET, &HeaderMap::new()).is_ok());
        let status = |h: &HeaderMap| check_same_origin(&a, &post, h).unwrap_err().status();
        let plain = headers(&[
            ("host", "study.test:8080"),
            ("origin", "http://study.test:8080"),
            ("content-type", "text/plain"),
        ]);
        assert_eq!(status(&plain), StatusCode::UNSUPPORTED_MEDIA_TYPE);
        let cross = headers(&[
            ("host", "study.test:8080"),
            ("origin", "http://evil.test"),
            ("content-type", "application/json"),
        ]);
        assert_eq!(status(&cross), StatusCode::FORBIDDEN);
        let null = headers(&[
            ("host", "study.test:8080"),
            ("origin", "null"),
            ("content-type", "application/json"),
        ]);
        assert_eq!(status(&null), StatusCode::FORBIDDEN);
        let none = headers(&[
            ("host", "study.test:8080"),
            ("content-type", "application/json"),
        ]);
        assert_eq!(status(&none), StatusCode::FORBIDDEN);
        let fetch_site = headers(&[
            ("host", "study.test:8080"),
            ("sec-fetch-site", "same-origin"),
            ("content-type", "application/json"),
        ]);
        assert!(check_same_origin(&a, &post, &fetch_site).is_ok());
        // Behind a proxy with a public URL, the origin is the public one.
        let public = Access {
            public_url: Some("https://study.example.org".into()),
            ..Access::default()
        };
        let via_proxy = headers(&[
            ("host", "127.0.0.1:8080"),
            ("origin", "https://study.example.org"),
            ("content-type", "application/json"),
        ]);
        assert!(check_same_origin(&public, &post, &via_proxy).is_ok());
        assert!(check_same_origin(&public, &post, &ok).is_err());
    }
}
