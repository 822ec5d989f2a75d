//! Progress bars on stderr for the library's long jobs.

use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};
use tidepool_eval::progress::Observer;

/// Draws one bar per phase on stderr (hidden when stderr is not a terminal, where a line
/// per phase and one per tenth of it are printed instead).
pub struct Bars {
    bar: Mutex<Option<ProgressBar>>,
}

impl Bars {
    pub fn new() -> Self {
        Bars {
            bar: Mutex::new(None),
        }
    }

    pub fn finish(&self) {
        if let Some(b) = self.bar.lock().expect("progress lock").take() {
            b.finish();
        }
    }
}

impl Observer for Bars {
    fn phase(&self, phase: &str, total: usize) {
        let mut slot = self.bar.lock().expect("progress lock");
        if let Some(b) = slot.take() {
            b.finish();
        }
        let b = ProgressBar::new(total as u64);
        if b.is_hidden() {
            eprintln!("{phase}: {total} jobs");
        }
        b.set_style(
            ProgressStyle::with_template(
                "{prefix:>11} [{bar:40}] {pos}/{len} {elapsed} (eta {eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b.set_prefix(phase.to_string());
        *slot = Some(b);
    }

    fn tick(&self) {
        if let Some(b) = self.bar.lock().expect("progress lock").as_ref() {
            b.inc(1);
            // Without a terminal (a batch job's log) a line at every tenth of the phase.
            let (pos, len) = (b.position(), b.length().unwrap_or(0));
            if b.is_hidden() && len >= 10 && pos % len.div_ceil(10) == 0 {
                eprintln!(
                    "{}: {pos}/{len} after {:.0?}, eta {:.0?}",
                    b.prefix(),
                    b.elapsed(),
                    b.eta()
                );
            }
        }
    }
}
