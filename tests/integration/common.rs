//! Helpers shared by the integration test modules.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use mixplat::sweep::SweepOptions;

/// A fresh folder under the system temp dir, removed on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    /// `mixplat-{family}-{tag}-{pid}-{k}`, emptied first.
    pub fn new(family: &str, tag: &str) -> Self {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "mixplat-{family}-{tag}-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&dir);
        Self(dir)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// Default options without a progress bar.
pub fn quiet() -> SweepOptions {
    SweepOptions {
        progress: false,
        ..SweepOptions::default()
    }
}

/// Runs `f` on a fresh rayon pool of `threads` workers.
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// The shipped `scenarios/` folder.
pub fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// A file of the shipped `scenarios/` folder.
pub fn scenario(name: &str) -> PathBuf {
    scenarios_dir().join(name)
}

/// The error message a TOML text must produce (panics if it is accepted).
pub fn config_error(text: &str) -> String {
    match mixplat::config_file::parse_str(text, "t.toml") {
        Ok(f) => panic!("accepted:\n{text}\n→ {f:?}"),
        Err(e) => e.to_string(),
    }
}
