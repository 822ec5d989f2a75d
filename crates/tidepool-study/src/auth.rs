//! Credentials: participant session secrets (256 bits, in an `HttpOnly`, `SameSite=Strict`
//! cookie), short resume keys for another device, and admin login sessions. Only SHA-256
//! hashes of secrets are stored, so a copy of the database or a backup opens no session.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use axum::http::HeaderMap;
use axum::http::header::COOKIE;
use sha2::{Digest as _, Sha256};

use crate::error::{Result, StudyError};

/// The participant session cookie.
pub const SESSION_COOKIE: &str = "tidepool_session";
/// The admin session cookie.
pub const ADMIN_COOKIE: &str = "tidepool_admin";
/// How long a participant's session cookie lives (a study may span days).
pub const SESSION_MAX_AGE: Duration = Duration::from_secs(30 * 24 * 3600);
/// How long an admin login lasts.
pub const ADMIN_MAX_AGE: Duration = Duration::from_secs(12 * 3600);

/// The SHA-256 of a secret: what the store and the admin session table keep.
pub type SecretHash = [u8; 32];

/// `n` bytes from the operating system's random source.
fn random_bytes<const N: usize>() -> Result<[u8; N]> {
    let mut b = [0u8; N];
    getrandom::fill(&mut b)
        .map_err(|e| StudyError::Task(format!("the system random source failed: {e}")))?;
    Ok(b)
}

/// A fresh secret of 256 random bits, as 64 hex digits (a cookie value).
pub fn new_secret() -> Result<String> {
    let b: [u8; 32] = random_bytes()?;
    let mut s = String::with_capacity(64);
    for x in b {
        let _ = write!(s, "{x:02x}");
    }
    Ok(s)
}

/// The hash of a secret or key.
pub fn hash(secret: &str) -> SecretHash {
    Sha256::digest(secret.as_bytes()).into()
}

/// Compares without an early exit and with the length included, so the time taken does not
/// reveal a matching prefix.
pub fn same_secret(a: &[u8], b: &[u8]) -> bool {
    let mut diff = (a.len() ^ b.len()) as u8 | u8::from(a.len() != b.len());
    for i in 0..a.len().max(b.len()) {
        let x = a.get(i).copied().unwrap_or(0);
        let y = b.get(i).copied().unwrap_or(0);
        diff |= x ^ y;
    }
    diff == 0
}

/// Crockford's base-32 alphabet: no I, L, O or U, so a key read aloud or copied by hand
/// survives.
const KEY_ALPHABET: &[u8; 32] = b"0123456789ABCDEFGHJKMNPQRSTVWXYZ";

/// Symbols in a resume key: 16 of base 32, 80 bits, so that even its stored (unsalted)
/// hash in a stolen backup cannot be searched through.
pub const KEY_SYMBOLS: usize = 16;

/// A fresh resume key, shown as `XXXX-XXXX-XXXX-XXXX`.
pub fn new_resume_key() -> Result<String> {
    let b: [u8; KEY_SYMBOLS] = random_bytes()?;
    Ok(pretty_key(
        &b.iter()
            .map(|x| KEY_ALPHABET[usize::from(x & 31)] as char)
            .collect::<String>(),
    ))
}

/// A canonical key in groups of four, joined by `-`.
pub fn pretty_key(canonical: &str) -> String {
    let chars: Vec<char> = canonical.chars().collect();
    chars
        .chunks(4)
        .map(|c| c.iter().collect::<String>())
        .collect::<Vec<_>>()
        .join("-")
}

/// A resume key as typed, in its canonical form: upper case, without spaces and dashes, with
/// O read as 0 and I or L as 1 (Crockford's rule); `None` when it cannot be a key.
pub fn canonical_resume_key(typed: &str) -> Option<String> {
    let mut out = String::with_capacity(10);
    for c in typed.chars() {
        let c = match c.to_ascii_uppercase() {
            ' ' | '-' => continue,
            'O' => '0',
            'I' | 'L' => '1',
            c => c,
        };
        if !c.is_ascii() || !KEY_ALPHABET.contains(&(c as u8)) {
            return None;
        }
        out.push(c);
    }
    (out.len() == KEY_SYMBOLS).then_some(out)
}

/// The hash under which a resume key is stored (of its canonical form).
pub fn resume_hash(key: &str) -> Option<SecretHash> {
    canonical_resume_key(key).map(|k| hash(&k))
}

/// The value of cookie `name` in the request, if any.
pub fn cookie<'a>(headers: &'a HeaderMap, name: &str) -> Option<&'a str> {
    headers
        .get_all(COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|kv| kv.trim().split_once('='))
        .find(|(k, _)| *k == name)
        .map(|(_, v)| v.trim())
}

/// A `Set-Cookie` value for `name=value`, `HttpOnly`, `SameSite=Strict`, for the whole site,
/// `Secure` when the study is served over HTTPS; `None` for `value` deletes the cookie.
pub fn set_cookie(name: &str, value: Option<&str>, max_age: Duration, secure: bool) -> String {
    let (v, age) = match value {
        Some(v) => (v, max_age.as_secs()),
        None => ("", 0),
    };
    let secure = if secure { "; Secure" } else { "" };
    format!("{name}={v}; Path=/; Max-Age={age}; HttpOnly; SameSite=Strict{secure}")
}

/// Admin login sessions, in memory: a restart asks the admin to log in again.
#[derive(Debug, Default)]
pub struct AdminSessions {
    live: Mutex<HashMap<SecretHash, Instant>>,
}

impl AdminSessions {
    /// Opens a session; the secret for the cookie.
    pub fn open(&self) -> Result<String> {
        let secret = new_secret()?;
        let mut live = self.live.lock().unwrap_or_else(|e| e.into_inner());
        let now = Instant::now();
        live.retain(|_, t| now.duration_since(*t) < ADMIN_MAX_AGE);
        live.insert(hash(&secret), now);
        Ok(secret)
    }

    /// True when `secret` is an open session that has not expired.
    pub fn check(&self, secret: &str) -> bool {
        let live = self.live.lock().unwrap_or_else(|e| e.into_inner());
        live.get(&hash(secret))
            .is_some_and(|t| t.elapsed() < ADMIN_MAX_AGE)
    }

    /// Ends the session of `secret`, if open.
    pub fn close(&self, secret: &str) {
        let mut live = self.live.lock().unwrap_or_else(|e| e.into_inner());
        live.remove(&hash(secret));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn secrets_are_long_random_and_compared_in_full() {
        let (a, b) = (new_secret().unwrap(), new_secret().unwrap());
        assert_eq!(a.len(), 64);
        assert_ne!(a, b);
        assert!(same_secret(b"abc", b"abc"));
        assert!(!same_secret(b"abc", b"abd"));
        assert!(!same_secret(b"abc", b"abcd"));
        assert!(!same_secret(b"", b"a"));
        assert!(same_secret(b"", b""));
        // 256 lengths apart must not wrap to equal.
        assert!(!same_secret(&[0u8; 0], &[0u8; 256]));
    }

    #[test]
    fn resume_keys_survive_being_typed_by_hand() {
        let k = new_resume_key().unwrap();
        assert_eq!(k.len(), 19);
        assert_eq!((&k[4..5], &k[9..10], &k[14..15]), ("-", "-", "-"));
        let c = canonical_resume_key(&k).unwrap();
        assert_eq!(pretty_key(&c), k);
        let typed = k.to_lowercase().replace('-', " ");
        assert_eq!(canonical_resume_key(&typed), Some(c.clone()));
        let ok = |t: &str, want: &str| assert_eq!(canonical_resume_key(t).as_deref(), Some(want));
        ok("ABCD-EFGH-JKMN-PQRO", "ABCDEFGHJKMNPQR0");
        ok("abcd-efgh-jkmn-pqrl", "ABCDEFGHJKMNPQR1");
        assert_eq!(canonical_resume_key("ABCD-EFGH-JKMN-PQR"), None);
        assert_eq!(canonical_resume_key("ABCD-EFGH-JKMN-PQRU"), None);
        assert_eq!(resume_hash(&k), Some(hash(&c)));
    }

    #[test]
    fn cookies_are_found_by_exact_name_and_set_strictly() {
        let mut h = HeaderMap::new();
        h.append(
            COOKIE,
            "a=1; tidepool_session_x=2; tidepool_session=abc"
                .parse()
                .unwrap(),
        );
        assert_eq!(cookie(&h, SESSION_COOKIE), Some("abc"));
        assert_eq!(cookie(&h, ADMIN_COOKIE), None);
        let s = set_cookie(SESSION_COOKIE, Some("v"), SESSION_MAX_AGE, true);
        assert_eq!(
            s,
            "tidepool_session=v; Path=/; Max-Age=2592000; HttpOnly; SameSite=Strict; Secure"
        );
        assert!(set_cookie(ADMIN_COOKIE, None, ADMIN_MAX_AGE, false).contains("Max-Age=0;"));
    }

    #[test]
    fn admin_sessions_open_check_and_close() {
        let s = AdminSessions::default();
        let secret = s.open().unwrap();
        assert!(s.check(&secret));
        assert!(!s.check("other"));
        s.close(&secret);
        assert!(!s.check(&secret));
    }
}
