//! The one rerun policy of an output folder, for every command and example (README,
//! *Running again*):
//!
//! - **the same job list resumes**: what the folder already holds is reused (a campaign's
//!   finished chunks) or written again byte for byte (a study, an experiment);
//! - **another job list is refused** with a message naming `--fresh`, and nothing in the
//!   folder is touched;
//! - **`--fresh` starts over**: it removes only what the earlier job wrote there (the
//!   files its manifest names), then runs.
//!
//! Chunked campaigns (sweeps, ring campaigns) guard their folder with their own manifest
//! (`sweep.json`, `ring.json`, see `crate::campaign::chunked`). Everything else (a
//! single-platoon study, a library experiment) does it with a [`RunManifest`], `run.json`:
//! what ran (its kind and the hash of its full description) and the files it wrote.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use serde::{Deserialize, Serialize};

use crate::campaign::chunked::fnv1a64;
use crate::campaign::CampaignError;
use crate::output::write_atomic;

/// The manifest file of a folder written by a study or an experiment.
pub const RUN_MANIFEST: &str = "run.json";

/// What `run.json` records.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunManifest {
    /// What ran (`braking`, `beacon_loss`, …).
    pub kind: String,
    /// Hash of the job's full description (FNV-1a, 16 hex digits).
    pub hash: String,
    /// The files it wrote, relative to the folder, sorted.
    pub files: Vec<String>,
}

/// A folder claimed for one job by [`RunFolder::claim`]; [`RunFolder::record`] writes its
/// manifest once the job has run.
#[derive(Debug)]
pub struct RunFolder {
    dir: PathBuf,
    kind: String,
    hash: String,
    /// The files of the same job's earlier runs (its manifest's).
    earlier: Vec<String>,
    /// Every file in the folder when it was claimed, with its time and size.
    before: Files,
}

/// Files under a folder (relative paths) with their modification time and size.
type Files = BTreeMap<String, (Option<SystemTime>, u64)>;

/// The hash of a job's description.
fn hash_of(description: &str) -> String {
    format!("{:016x}", fnv1a64(description.as_bytes()))
}

impl RunFolder {
    /// Claims `dir` for the job `kind` described by `description` (its complete
    /// parameters, e.g. the resolved TOML file): a folder without `run.json` or with the
    /// same job's is claimed as is; another job's is refused
    /// ([`CampaignError::DifferentRun`]), unless `fresh`, which first removes the files
    /// that job wrote and its manifest.
    pub fn claim(
        dir: &Path,
        kind: &str,
        description: &str,
        fresh: bool,
    ) -> Result<Self, CampaignError> {
        let hash = hash_of(description);
        CampaignError::create_folder(dir)?;
        let path = dir.join(RUN_MANIFEST);
        let mut earlier = Vec::new();
        if let Some(found) = read_manifest(&path)? {
            if fresh {
                for f in &found.files {
                    remove_file(&dir.join(f))?;
                }
                remove_file(&path)?;
            } else if found.hash != hash || found.kind != kind {
                return Err(CampaignError::DifferentRun {
                    dir: dir.to_path_buf(),
                    found: found.kind,
                    expected: kind.to_owned(),
                });
            } else {
                earlier = found.files;
            }
        }
        let mut before = Files::new();
        list_files(dir, dir, &mut before)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            kind: kind.to_owned(),
            hash,
            earlier,
            before,
        })
    }

    /// Writes the manifest: the job and the files it wrote, those of its earlier runs and
    /// every file in the folder (sub-folders included) that is new or changed since
    /// [`RunFolder::claim`] (atomic writes replace a file, so a rewritten one has a new
    /// time). Returns its path.
    pub fn record(self) -> Result<PathBuf, CampaignError> {
        let mut now = Files::new();
        list_files(&self.dir, &self.dir, &mut now)?;
        let mut files: BTreeSet<String> = self
            .earlier
            .into_iter()
            .filter(|f| now.contains_key(f))
            .collect();
        for (f, stamp) in &now {
            if self.before.get(f) != Some(stamp) {
                files.insert(f.clone());
            }
        }
        files.remove(RUN_MANIFEST);
        let manifest = RunManifest {
            kind: self.kind,
            hash: self.hash,
            files: files.into_iter().collect(),
        };
        let path = self.dir.join(RUN_MANIFEST);
        let text = serde_json::to_string_pretty(&manifest).map_err(|e| {
            CampaignError::CorruptManifest {
                path: path.clone(),
                message: e.to_string(),
            }
        })?;
        write_atomic(&path, format!("{text}\n").as_bytes())?;
        Ok(path)
    }
}

/// The manifest at `path`, `None` if there is none.
fn read_manifest(path: &Path) -> Result<Option<RunManifest>, CampaignError> {
    let text = match fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(CampaignError::io(path)(e)),
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| CampaignError::CorruptManifest {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
}

/// Removes a file; one that is already gone is fine.
fn remove_file(path: &Path) -> Result<(), CampaignError> {
    match fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(CampaignError::io(path)(e)),
        _ => Ok(()),
    }
}

/// Adds to `out` every file under `dir` (relative to `root`) with its time and size.
fn list_files(root: &Path, dir: &Path, out: &mut Files) -> Result<(), CampaignError> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let path = e.path();
        let meta = e.metadata().map_err(CampaignError::io(&path))?;
        if meta.is_dir() {
            list_files(root, &path, out)?;
        } else if let Ok(rel) = path.strip_prefix(root) {
            out.insert(
                rel.to_string_lossy().into_owned(),
                (meta.modified().ok(), meta.len()),
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::fixtures::temp_folder;

    #[test]
    fn same_job_reclaims_another_is_refused_and_fresh_removes_only_its_files() {
        let dir = temp_folder("rerun");
        fs::create_dir_all(dir.join("sub")).unwrap();
        fs::write(dir.join("mine.txt"), "the user's").unwrap();
        let folder = RunFolder::claim(&dir, "braking", "configs = [-PL]", false).unwrap();
        fs::write(dir.join("configs.csv"), "a").unwrap();
        fs::write(dir.join("sub/trace.csv"), "b").unwrap();
        folder.record().unwrap();
        let m = read_manifest(&dir.join(RUN_MANIFEST)).unwrap().unwrap();
        assert_eq!(m.files, ["configs.csv", "sub/trace.csv"]);
        // the same job again: claimed; it keeps the files of its first run
        let again = RunFolder::claim(&dir, "braking", "configs = [-PL]", false).unwrap();
        fs::write(dir.join("notes.txt"), "written by the user meanwhile").unwrap();
        fs::write(dir.join("figure.svg"), "c").unwrap();
        again.record().unwrap();
        let m = read_manifest(&dir.join(RUN_MANIFEST)).unwrap().unwrap();
        // (notes.txt too: it appeared during the run)
        assert_eq!(
            m.files,
            ["configs.csv", "figure.svg", "notes.txt", "sub/trace.csv"]
        );
        fs::remove_file(dir.join("notes.txt")).unwrap();
        // another: refused, naming --fresh, nothing removed
        let e = RunFolder::claim(&dir, "braking", "configs = [-LP]", false).unwrap_err();
        assert!(e.to_string().contains("--fresh"), "{e}");
        assert!(dir.join("configs.csv").exists());
        // --fresh: the earlier job's files go, the user's file stays
        RunFolder::claim(&dir, "braking", "configs = [-LP]", true).unwrap();
        assert!(!dir.join("configs.csv").exists() && !dir.join("sub/trace.csv").exists());
        assert!(!dir.join(RUN_MANIFEST).exists());
        assert!(dir.join("mine.txt").exists());
        fs::remove_dir_all(&dir).unwrap();
    }
}
