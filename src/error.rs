//! Errors of the facade shared by its modules: a set-up that cannot run and a study that
//! cannot complete.

use sim_core::FieldError;
use vehicles::ConfigError;

use crate::kernel::ControllerFailure;

/// A set-up (a platoon run or a ring run) that cannot run. The simulation never
/// started; nothing was written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SetupError {
    /// A field outside its range, named by its key in the set-up
    /// (`controllers.acc.headway_s`, `channel.loss.loss`, …).
    #[error(transparent)]
    Field(#[from] FieldError),
    /// A bad configuration string.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Single-platoon runs need V0 to be `-`.
    #[error("configuration `{0}`: a single-platoon run needs V0 to be `-` (independent) and at least one follower")]
    NeedsIndependentHead(String),
    /// Fewer beacon offsets than vehicles.
    #[error("`comm.offsets`: {given} offsets given for {needed} vehicles")]
    OffsetCount {
        /// Offsets given.
        given: usize,
        /// Vehicles in the platoon.
        needed: usize,
    },
    /// A controller replacement for a vehicle that does not exist or is V0.
    #[error(
        "cannot replace the controller of vehicle {0}: only followers V1..V(N-1) can be replaced"
    )]
    NoSuchFollower(usize),
    /// A controller replacement after the run has started.
    #[error("cannot replace the controller of vehicle {0}: the run has already started")]
    AlreadyStarted(usize),
    /// Ring: a platoon does not fit on the road.
    #[error("a platoon of {n} vehicles needs {needed_m:.1} m but the ring is {length_m} m long")]
    PlatoonTooLong {
        /// Platoon size.
        n: usize,
        /// Its length at standstill, gaps included \[m\].
        needed_m: f64,
        /// Ring length \[m\].
        length_m: f64,
    },
    /// Ring: the vehicles of a lane do not fit with a positive gap in front of each.
    #[error("lane {lane}: {vehicles} vehicles need {needed_m:.1} m, more than the ring's {length_m} m (density too high)")]
    TooDense {
        /// The lane.
        lane: usize,
        /// Vehicles in it.
        vehicles: usize,
        /// Their lengths plus the standstill gaps \[m\].
        needed_m: f64,
        /// Ring length \[m\].
        length_m: f64,
    },
}

/// Why a study could not be completed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// The caller's [`crate::stop::StopCheck`] stopped the study.
    #[error(transparent)]
    Cancelled(#[from] crate::stop::Cancelled),
    /// A run could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// No homogeneous baseline run for a controller that the configuration uses.
    #[error("no homogeneous baseline for controller {0} (N={1})")]
    MissingBaseline(char, usize),
    /// Baseline and configuration differ in N or scenario.
    #[error("baseline `{baseline}` does not match configuration `{config}` (N or scenario)")]
    BaselineMismatch {
        /// The baseline's configuration.
        baseline: String,
        /// The configuration.
        config: String,
    },
    /// A configuration with fewer than two vehicles has no followers to measure.
    #[error("configuration `{0}` has no followers")]
    NoFollowers(String),
    /// Configurations of different lengths in one study.
    #[error(
        "all configurations of a study must have the same N: `{0}` has {1} vehicles, expected {2}"
    )]
    MixedLengths(String, usize, usize),
    /// Nothing to run.
    #[error("no configurations given")]
    Empty,
    /// A law returned a non-finite acceleration: the run has no metrics.
    #[error("configuration `{config}`: {failure}")]
    Controller {
        /// The configuration that failed.
        config: String,
        /// Which vehicle, when, and what it returned.
        failure: ControllerFailure,
    },
}

/// What a binary's `main` returns for `result` (the examples'): success, or the error
/// printed on stderr as one ordinary line, `error: …` with its causes after colons
/// (`{:#}`, as `anyhow` shows a chain), never a backtrace, and a failure status.
///
/// ```no_run
/// fn run() -> Result<(), String> {
///     Err("no such configuration".into())
/// }
/// fn main() -> std::process::ExitCode {
///     mixplat::exit_code(run())
/// }
/// ```
pub fn exit_code<E: std::fmt::Display>(result: Result<(), E>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
