//! How the server knows where a participant is: a scenario's mission rebuilt by replaying the
//! stored clicks through the same [`Mission`] the robots use, each replayed reveal checked
//! against the stored one; and the cache of open missions ([`Missions`]) that spares replaying
//! every click on every click.

use std::collections::HashMap;

use tidepool_core::path::{Mission, MissionConfig, Reveal};
use tidepool_core::{Cell, Field};

use crate::config::StudyConfig;
use crate::error::{Result, StudyError};
use crate::store::{ClickRow, ParticipantRow};

/// Missions of open scenarios as the last committed clicks left them, keyed by
/// (participant id, scenario), with their click count; saves replaying every stored click on
/// every click. An entry is taken out while a click uses it and put back only when that click
/// succeeded, and the whole cache is dropped whenever a commit fails, so it never holds a
/// state the database does not.
#[derive(Debug, Default)]
pub struct Missions {
    map: HashMap<(i64, usize), (Mission, usize)>,
}

impl Missions {
    /// Takes the mission of (participant, scenario) if it holds exactly `clicks` clicks.
    pub(crate) fn take(
        &mut self,
        participant: i64,
        scenario: usize,
        clicks: usize,
    ) -> Option<Mission> {
        match self.map.remove(&(participant, scenario)) {
            Some((m, n)) if n == clicks => Some(m),
            _ => None,
        }
    }

    /// Keeps `mission`, which holds `clicks` committed (or about to be committed) clicks.
    pub(crate) fn put(
        &mut self,
        participant: i64,
        scenario: usize,
        mission: Mission,
        clicks: usize,
    ) {
        // Bound memory on a long study: a mission is ~8 KB; 4096 open scenarios ~ 32 MB.
        if self.map.len() >= 4096 {
            self.map.clear();
        }
        self.map.insert((participant, scenario), (mission, clicks));
    }

    pub(crate) fn clear(&mut self) {
        self.map.clear();
    }
}

/// The field of `scenario`, which the participant's row says they run.
fn field_of<'a>(cfg: &'a StudyConfig, p: &ParticipantRow, scenario: usize) -> Result<&'a Field> {
    cfg.field(scenario).ok_or_else(|| {
        StudyError::Integrity(format!(
            "scenario {scenario} of {:?} is not configured",
            p.code
        ))
    })
}

/// The mission of `scenario` over `field` for `p`, rebuilt from `clicks` (`each` sees every
/// replayed reveal); each replayed reveal must equal the stored one, so a changed field or a
/// damaged row is caught instead of silently re-scored.
pub fn replay(
    field: &Field,
    p: &ParticipantRow,
    scenario: usize,
    clicks: &[ClickRow],
    mut each: impl FnMut(&ClickRow, &Reveal),
) -> Result<Mission> {
    let rules = MissionConfig {
        budget: p.budget,
        max_waypoints: p.max_waypoints,
        start: None,
        budget_m: None,
    };
    let mut m = Mission::new(field.clone(), rules)?;
    for c in clicks {
        let r = m.tell(c.cell).map_err(|e| {
            StudyError::Integrity(format!(
                "replaying click {} of scenario {scenario}: {e}",
                c.seq
            ))
        })?;
        let same = r.samples.len() == c.revealed.len()
            && r.samples.iter().zip(&c.revealed).all(|(s, v)| {
                s.cell == Cell::new(v.col, v.row) && s.value.to_bits() == v.value.to_bits()
            });
        if !same {
            return Err(StudyError::Integrity(format!(
                "click {} of scenario {scenario} of {:?} revealed other cells than stored \
                 (were the scenario fields changed?)",
                c.seq, p.code
            )));
        }
        each(c, &r);
    }
    Ok(m)
}

pub(super) fn replay_current(
    cfg: &StudyConfig,
    p: &ParticipantRow,
    scenario: usize,
    clicks: &[ClickRow],
) -> Result<Mission> {
    replay(field_of(cfg, p, scenario)?, p, scenario, clicks, |_, _| {})
}
