//! Errors of the facade.

use sim_core::FieldError;
use vehicles::ConfigError;

/// A set-up that cannot run. The simulation never started; nothing was written.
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
}
