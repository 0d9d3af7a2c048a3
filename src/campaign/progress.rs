//! The campaigns' progress bar: indicatif's, on stderr, with the `cli` feature; without
//! it a bar that draws nothing. The runs and their outputs are the same either way.

#[cfg(feature = "cli")]
pub(crate) use indicatif::ProgressBar;

/// A progress bar of `len` `unit`s on stderr, hidden unless `enabled`, stderr is a
/// terminal and there is something to do.
#[cfg(feature = "cli")]
pub(crate) fn progress_bar(enabled: bool, len: u64, unit: &str) -> ProgressBar {
    use std::io::IsTerminal as _;

    use indicatif::{ProgressDrawTarget, ProgressStyle};

    if !(enabled && std::io::stderr().is_terminal()) || len == 0 {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(&format!(
        "{{elapsed_precise}} {{wide_bar}} {{pos}}/{{len}} {unit}, {{per_sec}}, ETA {{eta}}"
    )) {
        bar.set_style(style);
    }
    bar
}

/// A progress bar that draws nothing (the `cli` feature draws one on stderr).
#[cfg(not(feature = "cli"))]
pub(crate) struct ProgressBar;

#[cfg(not(feature = "cli"))]
impl ProgressBar {
    /// Counts `delta` more units done (nothing to draw).
    pub(crate) fn inc(&self, _delta: u64) {}

    /// Removes the bar (nothing to remove).
    pub(crate) fn finish_and_clear(&self) {}
}

/// A bar that draws nothing: progress bars need the `cli` feature.
#[cfg(not(feature = "cli"))]
pub(crate) fn progress_bar(_enabled: bool, _len: u64, _unit: &str) -> ProgressBar {
    ProgressBar
}
