//! The pictures of scenario sets (the figures of runs come from `tidepool_eval::figures`).

use std::path::Path;

use anyhow::Result;
use tidepool_core::Cell;
use tidepool_eval::figures::field_picture;

use crate::cmd::common::LoadedScenario;

/// A picture of one scenario, with a path (start first) when given.
pub fn scenario_picture(dir: &Path, s: &LoadedScenario, path: &[Cell]) -> Result<()> {
    field_picture(
        &s.field,
        match s.family {
            tidepool_core::scenario::Family::Field => format!("Scenario {} (own field)", s.id),
            _ => format!("Scenario {} ({} field)", s.id, s.family),
        },
        path,
        dir,
        &format!("scenario_{:02}", s.id),
    )?;
    Ok(())
}
