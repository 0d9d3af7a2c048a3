//! Per-step trace output: one CSV row per vehicle and sample instant, streamed to disk.
//!
//! ```text
//! time_s,vehicle,lane,x,v,a,u,gap
//! 0,0,0,0,27.77777777777778,0,0,
//! 0,1,0,-9.5,27.77777777777778,0,0,5.5
//! ```
//!
//! - `x` front-bumper position \[m\], `v` speed \[m/s\], `a` realised acceleration
//!   \[m/s²\], `u` stored controller output \[m/s²\], `gap` bumper-to-bumper distance to the
//!   predecessor \[m\] (empty for V0); `lane` is 0 on a single-platoon road.
//! - [`TraceFile`] is an [`Observer`] writing every sample instant
//!   ([`crate::PlatoonSimulation::add_observer`]; on the ring every control step,
//!   [`crate::ring::RingSimulation::add_observer`]).
//! - **Streamed**: rows go through a [`BufWriter`] to a temporary file next to the
//!   target, never collected in memory.
//! - **Atomic**: [`TraceFile::finish`] flushes, syncs and renames the temporary file onto
//!   the target; on an error (or if `finish` is never called) the temporary file is
//!   removed and the target is left untouched.
//!
//! ```
//! use mixplat::output::trace::TraceFile;
//! use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
//!
//! let dir = std::env::temp_dir().join(format!("mixplat-trace-doc-{}", std::process::id()));
//! let path = dir.join("trace.csv");
//! let mut setup = PlatoonSetup::new(ScenarioKind::Braking);
//! setup.start_s = 1.0;
//! let file = TraceFile::create(&path)?;
//! let mut sim = PlatoonSimulation::new(&setup, &"-PL".parse()?)?;
//! sim.add_observer(Box::new(file.clone()));
//! let outcome = sim.run();
//! let rows = file.finish()?;
//! assert_eq!(rows, 3 * (outcome.summary.steps + 1)); // V0, V1, V2 at every sample
//! let text = std::fs::read_to_string(&path)?;
//! assert!(text.starts_with("time_s,vehicle,lane,x,v,a,u,gap\n"));
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fs::{self, File};
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use vehicles::VehicleState;

use crate::kernel::{Observer, StepView};
use crate::output::OutputError;

/// The trace CSV header.
pub const TRACE_HEADER: &str = "time_s,vehicle,lane,x,v,a,u,gap";

static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

struct Inner {
    target: PathBuf,
    tmp: PathBuf,
    writer: Option<BufWriter<File>>,
    rows: u64,
    error: Option<std::io::Error>,
    line: String,
}

impl Inner {
    fn write_row(&mut self, time_s: f64, vehicle: usize, lane: usize, s: &VehicleState, gap: f64) {
        use std::fmt::Write as _;
        self.line.clear();
        let _ = write!(
            self.line,
            "{time_s},{vehicle},{lane},{},{},{},{},",
            s.position, s.speed, s.acceleration, s.command
        );
        if !gap.is_nan() {
            let _ = write!(self.line, "{gap}");
        }
        self.line.push('\n');
        if let Some(w) = self.writer.as_mut() {
            if let Err(e) = w.write_all(self.line.as_bytes()) {
                self.error = Some(e);
                self.writer = None;
            } else {
                self.rows += 1;
            }
        }
    }
}

impl Drop for Inner {
    fn drop(&mut self) {
        // not finished (or failed): leave no temporary file behind
        self.writer = None;
        let _ = fs::remove_file(&self.tmp);
    }
}

/// A trace CSV being written (see the module docs). Clones share the file: hand one to
/// the simulation, keep one to [`finish`](TraceFile::finish).
#[derive(Clone)]
pub struct TraceFile {
    inner: Arc<Mutex<Inner>>,
}

impl std::fmt::Debug for TraceFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let g = self.lock();
        f.debug_struct("TraceFile")
            .field("target", &g.target)
            .field("rows", &g.rows)
            .finish()
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl TraceFile {
    /// Opens a temporary file next to `path` (creating the folder) and writes the header.
    pub fn create(path: &Path) -> Result<Self, OutputError> {
        let parent = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent).map_err(io_err(&parent))?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "trace.csv".into());
        let tmp = parent.join(format!(
            ".{name}.{}.{}.tmp",
            std::process::id(),
            TMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let file = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(io_err(&tmp))?;
        let mut writer = BufWriter::with_capacity(1 << 16, file);
        let header = writer.write_all(format!("{TRACE_HEADER}\n").as_bytes());
        let inner = Inner {
            target: path.to_path_buf(),
            tmp,
            writer: Some(writer),
            rows: 0,
            error: None,
            line: String::with_capacity(128),
        };
        if let Err(e) = header {
            return Err(OutputError::Io {
                path: inner.tmp.clone(),
                source: e,
            });
        }
        Ok(Self {
            inner: Arc::new(Mutex::new(inner)),
        })
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The final path.
    pub fn path(&self) -> PathBuf {
        self.lock().target.clone()
    }

    /// Flushes, syncs and renames the trace onto its path; returns the number of rows.
    /// On any write error (now or during the run) the temporary file is removed and the
    /// error returned.
    pub fn finish(&self) -> Result<u64, OutputError> {
        let mut g = self.lock();
        let tmp = g.tmp.clone();
        if let Some(e) = g.error.take() {
            g.writer = None;
            let _ = fs::remove_file(&tmp);
            return Err(OutputError::Io {
                path: tmp,
                source: e,
            });
        }
        let Some(writer) = g.writer.take() else {
            return Err(OutputError::Io {
                path: g.target.clone(),
                source: std::io::Error::other("trace already finished"),
            });
        };
        let target = g.target.clone();
        let result = (|| {
            let file = writer.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            drop(file);
            fs::rename(&tmp, &target)
        })();
        match result {
            Ok(()) => Ok(g.rows),
            Err(source) => {
                let _ = fs::remove_file(&tmp);
                Err(OutputError::Io {
                    path: target,
                    source,
                })
            }
        }
    }

    /// Drops the trace: removes the temporary file, leaves the target untouched.
    pub fn abandon(&self) {
        let mut g = self.lock();
        g.writer = None;
        let _ = fs::remove_file(&g.tmp);
    }
}

/// One row per vehicle at every sample: `gaps[i]` NaN writes an empty gap, an empty
/// `lanes` lane 0.
impl Observer for TraceFile {
    fn on_sample(&mut self, view: &StepView<'_>) {
        let time_s = view.time.as_secs_f64();
        let mut g = self.lock();
        for (i, s) in view.states.iter().enumerate() {
            let gap = view.gaps.get(i).copied().unwrap_or(f64::NAN);
            let lane = view.lanes.get(i).copied().unwrap_or(0);
            g.write_row(time_s, i, lane, s, gap);
        }
    }
}
