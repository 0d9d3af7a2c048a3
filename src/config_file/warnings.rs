//! What is valid in a file but probably not what its author meant: `mixplat validate`
//! prints these warnings under the file's `ok` line, `mixplat run` and `sweep` on stderr
//! before running.
//!
//! - a sinusoid faster than the step can carry (above the Nyquist limit 1/(2·dt_s), or,
//!   for Plexe's CC leader, 1/(2·cc_update_s) of its set-point updates);
//! - an entry repeated in a list of the `[grid]` (or in `configs`): the job runs once;
//! - a ring whose measured window is shorter than one loop-detector interval.

use std::path::Path;

use crate::config_file::{
    merged_document, parse_str_with, ConfigFileError, Override, ScenarioFile,
};
use crate::platoon::scenario::{PlatoonSetup, Scenario, SinusoidLeader};

/// The warnings of `file`, read from `text` (see the module docs), in plain words.
pub fn warnings(text: &str, file: &ScenarioFile) -> Vec<String> {
    warnings_with(text, &[], file)
}

/// The warnings of `file`, read from `text` with `overrides` applied.
fn warnings_with(text: &str, overrides: &[Override], file: &ScenarioFile) -> Vec<String> {
    let mut out = Vec::new();
    match file {
        ScenarioFile::Experiment(e) => sinusoid(&e.setup, "scenario", &mut out),
        ScenarioFile::Campaign(c) => {
            for g in c.sweep.groups() {
                sinusoid(&g.setup, "sinusoidal", &mut out);
            }
        }
        ScenarioFile::Ring(r) => {
            let base = &r.campaign.base;
            if base.measure_s < base.detector_interval_s {
                out.push(format!(
                    "`measure_s` = {} s is shorter than one loop-detector interval \
                     (`detector_interval_s` = {} s): the throughput rests on less than one \
                     detector count",
                    base.measure_s, base.detector_interval_s
                ));
            }
        }
        ScenarioFile::Named(_) => {}
    }
    out.sort();
    out.dedup();
    if let Some(document) = merged_document(text, overrides) {
        out.extend(repeated_entries(&document));
    }
    out
}

/// The sinusoid of `setup`, if any, against the step's and the set point's Nyquist
/// limits; `table` is where the file gives its parameters.
fn sinusoid(setup: &PlatoonSetup, table: &str, out: &mut Vec<String>) {
    let Scenario::Sinusoidal(p) = &setup.scenario else {
        return;
    };
    let step_limit = 0.5 / setup.dt_s;
    if p.frequency_hz > step_limit {
        out.push(format!(
            "`{table}.frequency_hz` = {} Hz is above the step's Nyquist limit \
             1/(2·dt_s) = {step_limit} Hz: the leader's sinusoid is aliased",
            p.frequency_hz
        ));
    } else if p.leader == SinusoidLeader::Cc && p.frequency_hz > 0.5 / p.cc_update_s {
        out.push(format!(
            "`{table}.frequency_hz` = {} Hz is above the Nyquist limit of the CC leader's \
             set-point updates, 1/(2·cc_update_s) = {} Hz: the leader's sinusoid is aliased",
            p.frequency_hz,
            0.5 / p.cc_update_s
        ));
    }
}

/// Every list of the `[grid]` table and the top-level `configs` that repeats an entry.
fn repeated_entries(root: &toml::Table) -> Vec<String> {
    let mut lists: Vec<(String, &toml::value::Array)> = Vec::new();
    if let Some(toml::Value::Array(a)) = root.get("configs") {
        lists.push(("configs".into(), a));
    }
    if let Some(toml::Value::Table(grid)) = root.get("grid") {
        for (k, v) in grid {
            if let toml::Value::Array(a) = v {
                lists.push((format!("grid.{k}"), a));
            }
        }
    }
    let mut out = Vec::new();
    for (key, list) in lists {
        let mut seen: Vec<&toml::Value> = Vec::new();
        let mut repeated: Vec<String> = Vec::new();
        for v in list {
            if seen.contains(&v) {
                let shown = v.to_string();
                if !repeated.contains(&shown) {
                    repeated.push(shown);
                }
            } else {
                seen.push(v);
            }
        }
        if !repeated.is_empty() {
            out.push(format!(
                "`{key}` repeats {}: each run is made once",
                repeated.join(", ")
            ));
        }
    }
    out
}

/// Reads a file with its warnings ([`crate::config_file::load_file`] and [`warnings`]).
pub fn load_file_warned(path: &Path) -> Result<(ScenarioFile, Vec<String>), ConfigFileError> {
    load_file_warned_with(path, &[])
}

/// Reads a file with `overrides` applied ([`crate::config_file::load_file_with`]) and
/// the warnings of the result.
pub fn load_file_warned_with(
    path: &Path,
    overrides: &[Override],
) -> Result<(ScenarioFile, Vec<String>), ConfigFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigFileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let file = parse_str_with(&text, &path.display().to_string(), overrides)?;
    let found = warnings_with(&text, overrides, &file);
    Ok((file, found))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config_file::parse_str;

    fn warned(text: &str) -> Vec<String> {
        let file = parse_str(text, "w.toml").unwrap();
        warnings(text, &file)
    }

    #[test]
    fn a_sinusoid_above_nyquist_is_a_warning() {
        // 1/(2·0.1 s) = 5 Hz
        let fast = "kind = \"sinusoidal\"\nconfigs = [\"-PL\"]\ndt_s = 0.1\n[scenario]\nfrequency_hz = 6.0\n";
        let w = warned(fast);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains("frequency_hz") && w[0].contains("5 Hz"),
            "{w:?}"
        );
        assert!(warned(&fast.replace("6.0", "4.0")).is_empty());
        // Plexe's CC leader resamples its set point every cc_update_s = 0.5 s → 1 Hz
        let cc = "kind = \"sinusoidal\"\nconfigs = [\"-PL\"]\n[scenario]\nleader = \"cc\"\ncc_update_s = 0.5\nfrequency_hz = 1.5\n";
        let w = warned(cc);
        assert!(w.len() == 1 && w[0].contains("cc_update_s"), "{w:?}");
    }

    #[test]
    fn repeated_grid_entries_and_a_short_ring_window_are_warnings() {
        let text = "kind = \"campaign\"\n[grid]\nscenarios = [\"braking\"]\nn = [3, 3]\nalphabets = [\"PL\"]\nseeds = [1, 2, 1]\n";
        let w = warned(text);
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(
            w.iter().any(|x| x.starts_with("`grid.n` repeats 3")),
            "{w:?}"
        );
        assert!(
            w.iter().any(|x| x.starts_with("`grid.seeds` repeats 1")),
            "{w:?}"
        );
        let ring = "kind = \"ring\"\nlength_m = 600.0\nmeasure_s = 10.0\n";
        let w = warned(ring);
        assert!(
            w.len() == 1 && w[0].contains("detector_interval_s"),
            "{w:?}"
        );
        assert!(warned(&ring.replace("10.0", "30.0")).is_empty());
    }

    /// An override is warned about as the file would be.
    #[test]
    fn a_repeated_entry_of_an_override_is_a_warning() {
        let text = "kind = \"campaign\"\n[grid]\nscenarios = [\"braking\"]\nn = [3]\nalphabets = [\"PL\"]\n";
        let set: Vec<Override> = vec!["grid.seeds=[4, 4]".parse().unwrap()];
        let file = parse_str_with(text, "w.toml", &set).unwrap();
        let w = warnings_with(text, &set, &file);
        assert!(
            w.len() == 1 && w[0].starts_with("`grid.seeds` repeats 4"),
            "{w:?}"
        );
        assert!(warnings_with(text, &[], &file).is_empty());
    }
}
