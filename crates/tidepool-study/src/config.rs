//! What a study runs: its scenarios, their order per participant, the optional practice
//! field, the mission rules and the admin token.

use rand::Rng as _;
use tidepool_core::path::{HUMAN_RULES, MissionConfig};
use tidepool_core::rng::stream;
use tidepool_core::{Field, Grid};

use crate::codes::Roster;
use crate::error::{Result, StudyError};
use crate::study_file::Design;

/// Per-address limits and request deadlines of the study server. The defaults let a lab of
/// 30 people behind one NAT address start together and click freely, and make guessing a
/// resume key or flooding the store hopeless.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Joins (and admin logins) one address may make at once...
    pub join_burst: u32,
    /// ...and per minute after that.
    pub joins_per_minute: u32,
    /// Participant requests (clicks, state, finish, survey) one address may make at once...
    pub request_burst: u32,
    /// ...and per second after that.
    pub requests_per_second: u32,
    /// A request (its body included) must be received and answered within this time.
    pub request_timeout: std::time::Duration,
    /// An admin request (an export of a large study) must be answered within this time.
    pub admin_timeout: std::time::Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            join_burst: 30,
            joins_per_minute: 30,
            request_burst: 200,
            requests_per_second: 50,
            request_timeout: std::time::Duration::from_secs(10),
            admin_timeout: std::time::Duration::from_secs(120),
        }
    }
}

/// Who may join and how the study is reached: the roster, the public address (for same-origin
/// checks and `Secure` cookies), whether a proxy's forwarded headers are trusted, and where a
/// participant goes at the end.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Access {
    /// Only these codes may join; `None`: any well-formed code.
    pub roster: Option<Roster>,
    /// The origin participants use, e.g. `https://study.example.org` (no path); `None`: the
    /// request's own `Host`.
    pub public_url: Option<String>,
    /// True when the server itself speaks TLS (`--tls-cert`).
    pub tls: bool,
    /// Trust `X-Forwarded-For` and `X-Forwarded-Proto` (only behind a proxy that sets them).
    pub behind_proxy: bool,
    /// Where a participant is sent after the survey (a recruitment site's completion link).
    pub completion_url: Option<String>,
    /// Host names the server answers to besides IP addresses, `localhost` and the public
    /// URL's host (a lab machine's own name, say); requests for any other name are refused,
    /// so a DNS-rebinding page cannot talk to the server through a visitor's browser.
    pub hosts: Vec<String>,
}

impl Access {
    /// Adds a host name the server answers to (lower-cased); refuses anything but a plain
    /// name (letters, digits, '.', '-', and an IPv6 literal's ':' '[' ']').
    pub fn add_host(&mut self, name: &str) -> Result<()> {
        let name = name.trim();
        let plain = !name.is_empty()
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | ':' | '[' | ']'));
        if !plain {
            return Err(StudyError::Config(format!(
                "host {name:?}: give a host name such as labpc.local (letters, digits, '.', '-')"
            )));
        }
        self.hosts.push(name.to_ascii_lowercase());
        Ok(())
    }

    /// True when cookies must be `Secure`: served over TLS, or publicly at an https address.
    pub fn https(&self) -> bool {
        self.tls
            || self
                .public_url
                .as_deref()
                .is_some_and(|u| u.starts_with("https://"))
    }
}

/// Checks an absolute http(s) URL given for `what`; with `origin_only`, also that it has no
/// path, query or fragment. Returns it without a trailing slash.
pub fn check_url(what: &str, url: &str, origin_only: bool) -> Result<String> {
    let bad = |why: &str| Err(StudyError::Config(format!("{what} {url:?}: {why}")));
    let rest = match url.split_once("://") {
        Some(("http" | "https", rest)) => rest,
        _ => return bad("must begin with http:// or https://"),
    };
    if url
        .chars()
        .any(|c| c.is_control() || c.is_whitespace() || c == '"' || c == '<' || c == '>')
    {
        return bad("must not contain spaces, quotes, angle brackets or control characters");
    }
    let host = rest.split(['/', '?', '#']).next().unwrap_or("");
    if host.is_empty() || host.contains('@') {
        return bad("needs a host (and no user name)");
    }
    let trimmed = url.trim_end_matches('/');
    if origin_only && trimmed.len() != url.len() - rest.len() + host.len() {
        return bad("must be an origin only, such as https://study.example.org (no path)");
    }
    Ok(trimmed.to_string())
}

/// Shortest admin token accepted (the generated one has 32 hex digits, 128 bits).
pub const MIN_TOKEN_CHARS: usize = 16;

/// A fresh admin token: 32 hex digits from the system's random source.
pub fn generate_token() -> String {
    let mut r = rand::rng();
    (0..32)
        .map(|_| format!("{:x}", r.random_range(0..16u8)))
        .collect()
}

impl Limits {
    /// The defaults with `joins_per_minute` joins per address at once and then per minute,
    /// and `requests_per_second` participant requests per second after a burst of four
    /// times that.
    pub fn per_address(joins_per_minute: u32, requests_per_second: u32) -> Limits {
        Limits {
            join_burst: joins_per_minute,
            joins_per_minute,
            request_burst: requests_per_second.saturating_mul(4),
            requests_per_second,
            ..Limits::default()
        }
    }
}

/// Scenario id of the practice field (real scenarios are numbered from 1).
pub const PRACTICE_ID: usize = 0;

/// One scenario of the study: its number (1-based, as in file names) and true field.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyScenario {
    /// Scenario number, 1-based (`scenario_NN`).
    pub id: usize,
    /// The true field the participant samples.
    pub field: Field,
}

pub use tidepool_core::record::Order;

/// The whole study configuration, checked by [`StudyConfig::check`] before the server starts.
#[derive(Debug, Clone)]
pub struct StudyConfig {
    /// The scenarios in their configured order.
    pub scenarios: Vec<StudyScenario>,
    /// How each participant's order is made.
    pub order: Order,
    /// Seed of the random orders.
    pub order_seed: u64,
    /// An optional practice field shown before the scenarios (off by default, as in the paper).
    pub practice: Option<Field>,
    /// Token required by the admin pages and API.
    pub admin_token: String,
    /// Cells a participant may reveal per scenario (the paper: 190).
    pub budget: usize,
    /// Waypoints a participant may set per scenario. The paper's humans had no limit but the
    /// budget; clicks on seen cells cost nothing, so this only bounds what one person can store.
    pub max_waypoints: usize,
    /// Who may join and how the study is reached.
    pub access: Access,
    /// Rate limits and deadlines.
    pub limits: Limits,
    /// Texts, survey and conditions: a study file's, or [`Design::paper`].
    pub design: Design,
    /// The study file as (name, text), recorded in the database with its hash; `None`: the
    /// built-in study.
    pub source: Option<(String, String)>,
    /// Start a new study version when the database holds another study file (otherwise the
    /// server refuses to start on it).
    pub new_study_version: bool,
    /// The version participants join under; set by [`crate::AppState::new`].
    pub study_version: i64,
}

impl StudyConfig {
    /// A study of `scenarios` with the paper's rules: fixed order, no practice, budget 190,
    /// and a waypoint limit (1000) high enough never to bind a real participant.
    pub fn new(scenarios: Vec<StudyScenario>, admin_token: impl Into<String>) -> Self {
        StudyConfig {
            scenarios,
            order: Order::Fixed,
            order_seed: 0,
            practice: None,
            admin_token: admin_token.into(),
            budget: HUMAN_RULES.budget,
            max_waypoints: HUMAN_RULES.max_waypoints,
            access: Access::default(),
            limits: Limits::default(),
            design: Design::paper(),
            source: None,
            new_study_version: false,
            study_version: 0,
        }
    }

    /// Checks everything a participant could later trip over: ids, grids, budget, token.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(StudyError::Config(m));
        if self.scenarios.is_empty() {
            return bad("a study needs at least one scenario".into());
        }
        if self.admin_token.chars().count() < MIN_TOKEN_CHARS {
            return bad(format!(
                "the admin token must have at least {MIN_TOKEN_CHARS} characters (a guessable \
                 token opens every participant's data)"
            ));
        }
        let mut ids: Vec<usize> = self.scenarios.iter().map(|s| s.id).collect();
        ids.sort_unstable();
        if ids.windows(2).any(|w| w[0] == w[1]) {
            return bad("scenario ids must be distinct".into());
        }
        if ids[0] == PRACTICE_ID {
            return bad("scenario ids start at 1 (0 is the practice field)".into());
        }
        let fields = self
            .scenarios
            .iter()
            .map(|s| &s.field)
            .chain(self.practice.as_ref());
        for f in fields {
            if f.grid().len() < 2 || f.values().len() != f.grid().len() {
                return bad("every field needs at least 2 cells and one value per cell".into());
            }
            if self.budget == 0 || self.budget > f.grid().len() {
                return bad(format!(
                    "budget {} is not in 1..={}",
                    self.budget,
                    f.grid().len()
                ));
            }
            if f.land().is_some() {
                // The start moves to water and the budget must fit the water reachable.
                if let Err(e) = tidepool_core::path::Mission::new(f.clone(), self.mission()) {
                    return bad(format!("a field with land: {e}"));
                }
            }
        }
        if self.max_waypoints == 0 {
            return bad("max_waypoints must be at least 1".into());
        }
        if let Some(u) = &self.access.public_url {
            check_url("the public URL", u, true)?;
        }
        if self.access.behind_proxy && self.access.public_url.is_none() {
            return bad(
                "a server behind a proxy needs its public URL (the address participants use), \
                 so that same-origin checks and resume links do not depend on the proxy's Host \
                 header"
                    .into(),
            );
        }
        if let Some(u) = &self.access.completion_url {
            check_url("the completion URL", u, false)?;
        }
        let d = &self.design;
        if d.conditions.is_empty() {
            return bad("a study needs at least one condition".into());
        }
        if d.assignment == crate::study_file::Assignment::Within
            && d.conditions.len() > self.scenarios.len()
        {
            return bad(format!(
                "{} conditions within participants need at least as many fields ({} given)",
                d.conditions.len(),
                self.scenarios.len()
            ));
        }
        let l = &self.limits;
        if l.join_burst == 0
            || l.joins_per_minute == 0
            || l.request_burst == 0
            || l.requests_per_second == 0
        {
            return bad("rate limits must be at least 1".into());
        }
        Ok(())
    }

    /// The mission rules every participant scenario runs under (start: top-left).
    pub fn mission(&self) -> MissionConfig {
        MissionConfig {
            budget: self.budget,
            max_waypoints: self.max_waypoints,
            start: None,
            budget_m: None,
        }
    }

    /// The field of scenario `id` (the practice field for [`PRACTICE_ID`]).
    pub fn field(&self, id: usize) -> Option<&Field> {
        if id == PRACTICE_ID {
            return self.practice.as_ref();
        }
        self.scenarios.iter().find(|s| s.id == id).map(|s| &s.field)
    }

    /// The grid shown for scenario `id`.
    pub fn grid(&self, id: usize) -> Option<Grid> {
        self.field(id).map(|f| *f.grid())
    }

    /// The condition of each scenario (practice included: the condition of their first
    /// field, so they practise what they meet first) for the participant with `ordinal`.
    pub fn conditions_for(&self, ordinal: u64) -> std::collections::BTreeMap<usize, String> {
        let mut out: std::collections::BTreeMap<usize, String> = self
            .scenarios
            .iter()
            .enumerate()
            .map(|(i, s)| (s.id, self.design.condition_for(ordinal, i).name.clone()))
            .collect();
        if self.practice.is_some()
            && let Some(first) = self.order_for(ordinal).first()
        {
            let c = out[first].clone();
            out.insert(PRACTICE_ID, c);
        }
        out
    }

    /// The planner that assists on `scenario` for `p`, if their condition there has one.
    pub fn assist_for(
        &self,
        p: &crate::store::ParticipantRow,
        scenario: usize,
    ) -> Option<&tidepool_core::planner::Robot> {
        self.design.assist(p.condition(scenario))
    }

    /// The scenario ids in the order the participant with 0-based `ordinal` sees them.
    pub fn order_for(&self, ordinal: u64) -> Vec<usize> {
        let ids: Vec<usize> = self.scenarios.iter().map(|s| s.id).collect();
        match self.order {
            Order::Fixed => ids,
            Order::Random => {
                let mut rng = stream(self.order_seed, "study-order", ordinal);
                let mut out = ids;
                // Fisher-Yates: every permutation equally likely.
                for i in (1..out.len()).rev() {
                    out.swap(i, rng.random_range(0..=i));
                }
                out
            }
            Order::Counterbalanced => williams_row(ids.len(), ordinal)
                .into_iter()
                .map(|i| ids[i])
                .collect(),
        }
    }
}

/// Row `k` of a Williams design for `n` treatments (Williams 1949): 0, 1, n-1, 2, n-2, ...
/// shifted by the row number; for odd `n` the rows n..2n are the first n reversed.
fn williams_row(n: usize, k: u64) -> Vec<usize> {
    let rows = if n.is_multiple_of(2) { n } else { 2 * n } as u64;
    let k = (k % rows) as usize;
    let (shift, reverse) = (k % n, k >= n);
    let mut base = Vec::with_capacity(n);
    let (mut lo, mut hi) = (1usize, n);
    for j in 0..n {
        if j == 0 {
            base.push(0);
        } else if !j.is_multiple_of(2) {
            base.push(lo);
            lo += 1;
        } else {
            hi -= 1;
            base.push(hi);
        }
    }
    let mut row: Vec<usize> = base.into_iter().map(|x| (x + shift) % n).collect();
    if reverse {
        row.reverse();
    }
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(n: usize, order: Order) -> StudyConfig {
        let g = Grid::paper();
        let scenarios = (1..=n)
            .map(|id| StudyScenario {
                id,
                field: Field::new(g, vec![0.0; g.len()]).unwrap(),
            })
            .collect();
        StudyConfig {
            order,
            ..StudyConfig::new(scenarios, "token-123-456-789")
        }
    }

    #[test]
    fn williams_square_balances_positions_and_successors() {
        for n in [2usize, 4, 12, 3, 5] {
            let rows = if n.is_multiple_of(2) { n } else { 2 * n };
            let mut at_position = vec![vec![0; n]; n];
            let mut follows = vec![vec![0; n]; n];
            for k in 0..rows as u64 {
                let r = williams_row(n, k);
                let mut sorted = r.clone();
                sorted.sort_unstable();
                assert_eq!(sorted, (0..n).collect::<Vec<_>>(), "n {n} row {k}");
                for (p, &t) in r.iter().enumerate() {
                    at_position[t][p] += 1;
                }
                for w in r.windows(2) {
                    follows[w[0]][w[1]] += 1;
                }
            }
            let per = rows / n;
            assert!(at_position.iter().flatten().all(|&c| c == per), "n {n}");
            for (a, row) in follows.iter().enumerate() {
                for (b, &c) in row.iter().enumerate() {
                    let want = if a == b { 0 } else { rows / n };
                    assert_eq!(c, want, "n {n}: {a}->{b}");
                }
            }
        }
    }

    #[test]
    fn orders_are_permutations_and_recorded_choices_repeat() {
        let fixed = config(12, Order::Fixed);
        assert_eq!(fixed.order_for(5), (1..=12).collect::<Vec<_>>());
        let random = config(12, Order::Random);
        let a = random.order_for(3);
        assert_eq!(a, random.order_for(3));
        assert_ne!(a, random.order_for(4));
        let mut s = a.clone();
        s.sort_unstable();
        assert_eq!(s, (1..=12).collect::<Vec<_>>());
        let cb = config(12, Order::Counterbalanced);
        assert_eq!(cb.order_for(0), vec![1, 2, 12, 3, 11, 4, 10, 5, 9, 6, 8, 7]);
        assert_eq!(cb.order_for(12), cb.order_for(0));
    }

    #[test]
    fn check_rejects_what_would_break_a_session() {
        assert!(config(12, Order::Fixed).check().is_ok());
        let mut c = config(2, Order::Fixed);
        c.scenarios[1].id = 1;
        assert!(c.check().unwrap_err().to_string().contains("distinct"));
        let mut c = config(2, Order::Fixed);
        c.admin_token = "short".into();
        assert!(c.check().is_err());
        c.admin_token = "fifteen-chars-x".into();
        assert!(c.check().unwrap_err().to_string().contains("at least 16"));
        let mut c = config(2, Order::Fixed);
        c.access.behind_proxy = true;
        assert!(
            c.check()
                .unwrap_err()
                .to_string()
                .contains("needs its public URL")
        );
        let mut c = config(2, Order::Fixed);
        c.budget = 862;
        assert!(c.check().unwrap_err().to_string().contains("budget 862"));
        let mut c = config(2, Order::Fixed);
        c.access.public_url = Some("https://study.example.org/path".into());
        assert!(c.check().unwrap_err().to_string().contains("origin only"));
        c.access.public_url = Some("javascript:alert(1)".into());
        assert!(c.check().unwrap_err().to_string().contains("http://"));
        c.access.public_url = Some("https://study.example.org/".into());
        assert!(c.check().is_ok());
        assert!(c.access.https());
        c.access.completion_url =
            Some("https://app.prolific.com/submissions/complete?cc=AB12".into());
        assert!(c.check().is_ok());
        c.access.completion_url = Some("https://x.org/\"><script>".into());
        assert!(c.check().is_err());
    }
}
