//! Helpers shared by the integration test modules.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicU64, Ordering};

use mixplat::campaign::sweep::SweepOptions;
use mixplat::config_file::ScenarioFile;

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

/// Asserts that a TOML text is rejected with a message starting with `start` and
/// containing each of `parts`; returns the message.
#[track_caller]
pub fn assert_rejected(text: &str, start: &str, parts: &[&str]) -> String {
    let e = config_error(text);
    assert!(
        e.starts_with(start) && parts.iter().all(|p| e.contains(p)),
        "expected `{start}…` containing {parts:?}, got: {e}"
    );
    e
}

/// The names of the shipped `scenarios/*.toml` files, sorted.
pub fn shipped_scenarios() -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(scenarios_dir())
        .expect("scenarios/ exists")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    names
}

/// Asserts that a loaded file's resolved TOML ([`ScenarioFile::to_toml`]) loads back to
/// the same file (`name` names it in the message and gives the default name); returns
/// the TOML.
#[track_caller]
pub fn assert_resolved_round_trip(file: &ScenarioFile, name: &str) -> String {
    let text = file.to_toml().unwrap_or_else(|e| panic!("{name}: {e}"));
    match mixplat::config_file::parse_str(&text, name) {
        Ok(back) => assert!(
            back == *file,
            "{name}: the resolved file loads differently\n{text}"
        ),
        Err(e) => panic!("{name}: the resolved file is rejected: {e}\n{text}"),
    }
    text
}

/// Runs the `mixplat` binary in the crate's folder.
pub fn mixplat(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mixplat"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the mixplat binary runs")
}

/// Runs `mixplat`, asserts that it succeeded (showing its stderr if not); returns stdout.
#[track_caller]
pub fn mixplat_ok(args: &[&str]) -> String {
    let out = mixplat(args);
    assert!(
        out.status.success(),
        "mixplat {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs `mixplat`, asserts that it failed; returns stderr.
#[track_caller]
pub fn mixplat_fails(args: &[&str]) -> String {
    let out = mixplat(args);
    assert!(!out.status.success(), "mixplat {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Asserts that `mixplat validate --resolved FILE` prints, for each of `files`, pure
/// TOML on stdout (its `ok` line on stderr): a complete file that loads back to what
/// the file itself loads to, and resolves to the same text again.
#[track_caller]
pub fn assert_validate_prints_resolved(files: &[PathBuf]) {
    let dir = TempDir::new("resolved", "round-trip");
    fs::create_dir_all(dir.path()).unwrap();
    for (k, file) in files.iter().enumerate() {
        let path = file.to_str().unwrap();
        let out = mixplat(&["validate", "--resolved", path]);
        let (text, status) = (
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        );
        assert!(out.status.success(), "{path}: {status}");
        assert!(status.starts_with(&format!("ok   {path}: ")), "{status}");
        let printed = mixplat::config_file::parse_str(&text, path)
            .unwrap_or_else(|e| panic!("{path}: {e}\n{text}"));
        assert!(
            printed == mixplat::config_file::load_file(Path::new(path)).unwrap(),
            "{path}: the printed file loads differently\n{text}"
        );
        // `> r.toml` validates and resolves to the same file, byte for byte
        let again = dir.path().join(format!("resolved-{k}.toml"));
        fs::write(&again, &text).unwrap();
        let twice = mixplat_ok(&["validate", "--resolved", again.to_str().unwrap()]);
        assert_eq!(
            twice, text,
            "{path}: resolving the resolved file changes it"
        );
    }
}

/// The file names of `paths`, in order.
pub fn file_names(paths: &[PathBuf]) -> Vec<String> {
    paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}
