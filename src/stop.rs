//! Stopping a long run on request: a [`StopCheck`] the caller hands to a campaign
//! (`campaign::SweepOptions::stop`, feature `files`) or a study
//! ([`crate::platoon::study::run_study_stoppable`]) is asked between jobs (and between the
//! slices of a long ring run); once it says stop, no new job starts, the jobs under way
//! finish or stop at their next slice, and the run returns [`Cancelled`]. What is written
//! is whole: a campaign keeps the chunks completed before (a rerun resumes from them) and
//! writes no final file; a study writes nothing. The outputs of a run that is not stopped
//! do not depend on the check.
//!
//! ```
//! use std::sync::atomic::{AtomicBool, Ordering};
//! use std::sync::Arc;
//!
//! use mixplat::platoon::study::run_study_stoppable;
//! use mixplat::stop::StopCheck;
//! use mixplat::{Configuration, PlatoonSetup, ScenarioKind, StudyError};
//!
//! let flag = Arc::new(AtomicBool::new(true)); // e.g. set by a Ctrl-C handler
//! let stop = StopCheck::from_flag(flag.clone());
//! let setup = PlatoonSetup::new(ScenarioKind::Braking);
//! let configs: Vec<Configuration> = vec!["-PL".parse()?];
//! let e = run_study_stoppable(&setup, &configs, None, &stop).unwrap_err();
//! assert!(matches!(e, StudyError::Cancelled(_)), "{e}");
//! flag.store(false, Ordering::Relaxed);
//! assert!(run_study_stoppable(&setup, &configs, None, &stop).is_ok());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The caller's answer to "stop now?", asked between jobs (see the module docs).
/// Cloning shares it.
#[derive(Clone)]
pub struct StopCheck(Arc<dyn Fn() -> bool + Send + Sync>);

impl StopCheck {
    /// Asks `should_stop` (from any of the pool's threads; it should be quick).
    pub fn new(should_stop: impl Fn() -> bool + Send + Sync + 'static) -> Self {
        Self(Arc::new(should_stop))
    }

    /// Stops once `flag` is set.
    pub fn from_flag(flag: Arc<AtomicBool>) -> Self {
        Self::new(move || flag.load(Ordering::Relaxed))
    }

    /// Whether to stop.
    pub fn should_stop(&self) -> bool {
        (self.0)()
    }

    /// `Err(Cancelled)` if the run is to stop.
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.should_stop() {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }
}

impl fmt::Debug for StopCheck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("StopCheck(..)")
    }
}

/// Two checks are equal when they are the same one (clones of one another).
impl PartialEq for StopCheck {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl Eq for StopCheck {}

/// A run stopped by its [`StopCheck`] before its end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "stopped on request before the end: nothing unfinished was written (a campaign keeps \
     its completed chunks and resumes from them)"
)]
pub struct Cancelled;
