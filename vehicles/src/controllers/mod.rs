//! The built-in control laws, one file each, each citing its source equation.

mod acc;
mod builtin;
mod gsbl;
mod leader;
mod path;
mod ploeg;

pub use acc::{cruise_control, Acc, AccParams, CcParams};
pub use builtin::{BuiltinController, ControllerParams, Role};
pub use gsbl::{Gsbl, GsblMode, GsblParams};
pub use leader::{LeaderDriver, LeaderMode};
pub use path::{Path, PathParams};
pub use ploeg::{Ploeg, PloegParams};
