//! The campaigns' progress report on stderr, with the `cli` feature (without it nothing
//! is drawn). The runs and their outputs are the same either way.
//!
//! Progress is counted in **cost** (vehicle-steps, each job's estimated before it runs),
//! not in jobs, so the ETA holds when jobs differ in size (an N = 16 platoon beside an
//! N = 4 one, a dense ring beside a sparse one); the number of jobs done is shown beside
//! it. A long ring run reports its own progress while it runs.
//!
//! - On a terminal: an indicatif bar (elapsed, bar, percent, jobs done, ETA).
//! - Otherwise (a log file, a batch system): a plain line every 10 s, or at every 5 % of
//!   the cost if that comes first (but never within 2 s of the previous line, so short
//!   campaigns stay quiet), e.g.
//!   `progress: 35 % (1 330/3 800 runs), 2m10s elapsed, ETA 4m02s`.
//! - Nothing with `SweepOptions::progress` off (the command line's `--quiet`).

#[cfg(feature = "cli")]
use std::sync::atomic::{AtomicU64, Ordering};
#[cfg(feature = "cli")]
use std::sync::Mutex;
#[cfg(feature = "cli")]
use std::time::{Duration, Instant};

/// The planned work of a campaign call: its cost (vehicle-steps) and its jobs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Work {
    /// Vehicle-steps (an estimate made before the runs).
    pub cost: u64,
    /// Jobs (runs or configurations).
    pub jobs: u64,
}

impl std::iter::Sum for Work {
    fn sum<I: Iterator<Item = Work>>(iter: I) -> Self {
        iter.fold(Work::default(), |a, w| Work {
            cost: a.cost.saturating_add(w.cost),
            jobs: a.jobs.saturating_add(w.jobs),
        })
    }
}

/// A progress report of a campaign call (see the module docs); shared by the worker
/// threads.
pub(crate) struct Progress {
    #[cfg(feature = "cli")]
    report: Option<Report>,
    /// The caller's stop request, looked at between jobs ([`Progress::check_stop`]).
    stop: Option<crate::stop::StopCheck>,
}

#[cfg(feature = "cli")]
struct Report {
    total: Work,
    unit: &'static str,
    done_cost: AtomicU64,
    done_jobs: AtomicU64,
    draw: Draw,
}

#[cfg(feature = "cli")]
enum Draw {
    Bar(indicatif::ProgressBar),
    Lines(Mutex<Lines>),
}

/// When the last plain line was written.
#[cfg(feature = "cli")]
struct Lines {
    start: Instant,
    last_line: Instant,
    /// The last 5 % step reported (0..=20).
    last_step: u64,
    /// Whether any line was written (then the report ends with a closing line).
    wrote: bool,
}

/// A plain line at least this often.
#[cfg(feature = "cli")]
const LINE_PERIOD: Duration = Duration::from_secs(10);
/// And at each such share of the cost [%]...
#[cfg(feature = "cli")]
const LINE_STEP_PERCENT: u64 = 5;
/// ...but never sooner than this after the previous line (or the start).
#[cfg(feature = "cli")]
const LINE_MIN_GAP: Duration = Duration::from_secs(2);

impl Progress {
    /// A report of `total` work counted in jobs called `unit` (`runs`, `jobs`): a bar on
    /// a terminal, plain lines otherwise; silent unless `enabled` and there is work.
    #[cfg_attr(not(feature = "cli"), allow(unused_variables))]
    pub(crate) fn new(enabled: bool, total: Work, unit: &'static str) -> Self {
        #[cfg(feature = "cli")]
        {
            use std::io::IsTerminal as _;

            use indicatif::{ProgressDrawTarget, ProgressStyle};

            if !enabled || total.cost == 0 {
                return Self {
                    report: None,
                    stop: None,
                };
            }
            let draw = if std::io::stderr().is_terminal() {
                let bar = indicatif::ProgressBar::with_draw_target(
                    Some(total.cost),
                    ProgressDrawTarget::stderr(),
                );
                if let Ok(style) = ProgressStyle::with_template(
                    "{elapsed_precise} {wide_bar} {percent:>3} % {msg}, ETA {eta}",
                ) {
                    bar.set_style(style);
                }
                bar.set_message(format!("0/{} {unit}", total.jobs));
                Draw::Bar(bar)
            } else {
                let now = Instant::now();
                Draw::Lines(Mutex::new(Lines {
                    start: now,
                    last_line: now,
                    last_step: 0,
                    wrote: false,
                }))
            };
            Self {
                report: Some(Report {
                    total,
                    unit,
                    done_cost: AtomicU64::new(0),
                    done_jobs: AtomicU64::new(0),
                    draw,
                }),
                stop: None,
            }
        }
        #[cfg(not(feature = "cli"))]
        Self { stop: None }
    }

    /// The same report, whose [`Progress::check_stop`] asks `stop`.
    pub(crate) fn stopping_on(mut self, stop: Option<crate::stop::StopCheck>) -> Self {
        self.stop = stop;
        self
    }

    /// `Err(Cancelled)` once the caller asked to stop (between jobs, between slices).
    pub(crate) fn check_stop(&self) -> Result<(), crate::stop::Cancelled> {
        self.stop
            .as_ref()
            .map_or(Ok(()), crate::stop::StopCheck::check)
    }

    /// `cost` more vehicle-steps done inside a job that is still running.
    #[cfg_attr(not(feature = "cli"), allow(unused_variables))]
    pub(crate) fn advance(&self, cost: u64) {
        #[cfg(feature = "cli")]
        if let Some(r) = &self.report {
            r.done_cost.fetch_add(cost, Ordering::Relaxed);
            r.show(cost, false);
        }
    }

    /// One job done, `cost` vehicle-steps of it not reported through
    /// [`Progress::advance`] yet.
    #[cfg_attr(not(feature = "cli"), allow(unused_variables))]
    pub(crate) fn job_done(&self, cost: u64) {
        #[cfg(feature = "cli")]
        if let Some(r) = &self.report {
            r.done_cost.fetch_add(cost, Ordering::Relaxed);
            r.done_jobs.fetch_add(1, Ordering::Relaxed);
            r.show(cost, true);
        }
    }

    /// Removes the bar; a plain report that wrote any line ends with one for the work
    /// done (every job counted).
    pub(crate) fn finish(&self) {
        #[cfg(feature = "cli")]
        if let Some(r) = &self.report {
            match &r.draw {
                Draw::Bar(bar) => bar.finish_and_clear(),
                Draw::Lines(lines) => {
                    if let Ok(lines) = lines.lock() {
                        if lines.wrote {
                            let done = r.done_cost.load(Ordering::Relaxed).min(r.total.cost);
                            let jobs = r.done_jobs.load(Ordering::Relaxed);
                            eprintln!(
                                "progress: {}",
                                plain_line(done, r.total, jobs, r.unit, lines.start.elapsed())
                            );
                        }
                    }
                }
            }
        }
    }
}

#[cfg(feature = "cli")]
impl Report {
    /// Draws the state after `delta` more cost (and a job more if `job`).
    fn show(&self, delta: u64, job: bool) {
        let done = self.done_cost.load(Ordering::Relaxed).min(self.total.cost);
        let jobs = self.done_jobs.load(Ordering::Relaxed);
        match &self.draw {
            Draw::Bar(bar) => {
                bar.inc(delta);
                if job {
                    bar.set_message(format!("{jobs}/{} {}", self.total.jobs, self.unit));
                }
            }
            Draw::Lines(lines) => {
                let Ok(mut lines) = lines.lock() else {
                    return;
                };
                let now = Instant::now();
                let step = done * 100 / self.total.cost / LINE_STEP_PERCENT;
                let since = now - lines.last_line;
                let due = since >= LINE_PERIOD || (step > lines.last_step && since >= LINE_MIN_GAP);
                if !due {
                    return;
                }
                lines.last_step = step;
                lines.last_line = now;
                lines.wrote = true;
                let elapsed = now - lines.start;
                eprintln!(
                    "progress: {}",
                    plain_line(done, self.total, jobs, self.unit, elapsed)
                );
            }
        }
    }
}

/// The text of a plain progress line: percent of the cost, jobs, elapsed time and the ETA
/// at the mean rate so far.
#[cfg(feature = "cli")]
fn plain_line(done: u64, total: Work, jobs: u64, unit: &str, elapsed: Duration) -> String {
    let percent = done * 100 / total.cost.max(1);
    let eta = if done == 0 {
        "unknown".to_string()
    } else {
        let left = elapsed.as_secs_f64() * (total.cost - done) as f64 / done as f64;
        minutes_seconds(left)
    };
    format!(
        "{percent} % ({jobs}/{} {unit}), {} elapsed, ETA {eta}",
        total.jobs,
        minutes_seconds(elapsed.as_secs_f64())
    )
}

/// `2m10s`, `45s`, `1h03m`.
#[cfg(feature = "cli")]
fn minutes_seconds(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s}s"),
        60..3600 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, s % 3600 / 60),
    }
}

#[cfg(all(test, feature = "cli"))]
mod tests {
    use super::*;

    #[test]
    fn plain_lines_weigh_by_cost() {
        let total = Work {
            cost: 1000,
            jobs: 4,
        };
        // one big job of four done: 70 % of the cost after 7 s, 3 s left at that rate
        let line = plain_line(700, total, 1, "runs", Duration::from_secs(7));
        assert_eq!(line, "70 % (1/4 runs), 7s elapsed, ETA 3s");
        assert_eq!(
            plain_line(0, total, 0, "runs", Duration::from_secs(1)),
            "0 % (0/4 runs), 1s elapsed, ETA unknown"
        );
        assert_eq!(minutes_seconds(130.0), "2m10s");
        assert_eq!(minutes_seconds(3780.0), "1h03m");
    }

    #[test]
    fn silent_when_disabled_or_empty() {
        let p = Progress::new(false, Work { cost: 10, jobs: 1 }, "runs");
        assert!(p.report.is_none());
        let p = Progress::new(true, Work::default(), "runs");
        assert!(p.report.is_none());
        p.job_done(5);
        p.finish();
    }
}
