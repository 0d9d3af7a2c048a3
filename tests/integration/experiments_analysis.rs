//! The analysis experiments as library calls (`mixplat::experiments::stability_report`,
//! `mixplat::experiments::exhaustive`): the files they write, a physical fact they must
//! report, resumability, and parameter validation.

use std::fs;
use std::path::Path;

use mixplat::experiments::exhaustive::{self, ExhaustiveParams};
use mixplat::experiments::stability_report::{self, StringStabilityParams};

use crate::common::TempDir;

/// Every case fails with an error naming its field (`` `field` ``), and nothing is
/// written into `dir`.
fn assert_rejected<P, T, E: std::fmt::Display>(
    dir: &Path,
    cases: impl IntoIterator<Item = (P, &'static str)>,
    run: impl Fn(&P, &Path) -> Result<T, E>,
) {
    for (params, field) in cases {
        match run(&params, dir) {
            Ok(_) => panic!("`{field}`: accepted"),
            Err(err) => assert!(
                err.to_string().contains(&format!("`{field}`")),
                "{field}: {err}"
            ),
        }
    }
    assert!(!dir.exists());
}

/// Homogeneous ACC with H = 1.2 s and τ = 0.5 s satisfies the classic string-stability
/// condition of the constant-time-headway policy (H ≥ 2τ), so every ratio |a_i/a_(i−1)|
/// is ≤ 1 on the whole grid.
#[test]
fn string_stability_of_homogeneous_acc_writes_figures_and_ratios_at_most_one() {
    let dir = TempDir::new("experiments-analysis", "ss");
    let params = StringStabilityParams {
        configs: vec!["-AAAA".into(), "-PLP".into()],
        duration_s: 40.0,
        points: 40,
        ..StringStabilityParams::default()
    };
    let setup = params.setup();
    assert_eq!(setup.controllers.acc.headway_s, 1.2);
    assert_eq!(setup.powertrain.lag_s, 0.5);
    let outcome = stability_report::run(&params, dir.path()).unwrap();
    assert_eq!(outcome.configs.len(), 2);
    let acc = &outcome.configs[0];
    assert_eq!(acc.config.to_string(), "-AAAA");
    assert!(acc.string_stability.is_string_stable(1e-9));
    for ratios in &acc.string_stability.ratios {
        assert_eq!(ratios.len(), 40);
        assert!(ratios.iter().all(|r| *r <= 1.0 + 1e-9), "{ratios:?}");
    }
    assert!(acc.continuous_worst_ratio <= 1.0 + 1e-9);
    assert!(acc.sigma_discrete < 0.0 && acc.sigma_continuous < 0.0);
    let mut files: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["gain_-AAAA.svg", "gain_-PLP.svg"]);
    for report in &outcome.configs {
        let svg = fs::read_to_string(&report.figure).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("|a_i / a_0|"));
        assert!(outcome
            .text
            .contains(&format!("   wrote {}\n", report.figure.display())));
    }
    assert!(outcome
        .text
        .contains(&format!("-AAAA: {} states", acc.states)));
    assert!(outcome.text.contains("→ string stable"));
}

#[test]
fn string_stability_rejects_bad_params_by_field_and_writes_nothing() {
    let dir = TempDir::new("experiments-analysis", "ss-bad");
    let d = StringStabilityParams::default;
    let cases = [
        (
            StringStabilityParams {
                amplitude_kmh: f64::NAN,
                ..d()
            },
            "amplitude_kmh",
        ),
        (
            StringStabilityParams {
                amplitude_kmh: 0.0,
                ..d()
            },
            "amplitude_kmh",
        ),
        (
            StringStabilityParams {
                duration_s: -5.0,
                ..d()
            },
            "duration_s",
        ),
        (
            StringStabilityParams {
                duration_s: f64::INFINITY,
                ..d()
            },
            "duration_s",
        ),
        (StringStabilityParams { points: 0, ..d() }, "points"),
        (
            StringStabilityParams {
                configs: vec![],
                ..d()
            },
            "configs",
        ),
        (
            StringStabilityParams {
                configs: vec!["-AXA".into()],
                ..d()
            },
            "configs",
        ),
        // would allocate 8 bytes per point per vehicle and configuration
        (
            StringStabilityParams {
                points: 100_000_000_000,
                ..d()
            },
            "points",
        ),
        (
            StringStabilityParams {
                points: stability_report::MAX_POINTS + 1,
                ..d()
            },
            "points",
        ),
        // shorter than the measured 3 periods of the 0.1 Hz sinusoid (30 s)
        (
            StringStabilityParams {
                duration_s: 29.0,
                ..d()
            },
            "duration_s",
        ),
    ];
    assert_rejected(dir.path(), cases, stability_report::run);
}

/// Configurations that parse but cannot be reported are rejected before anything is
/// written, even when valid ones (whose figures would be written first) precede them.
#[test]
fn string_stability_rejects_unusable_configs_before_writing() {
    let dir = TempDir::new("experiments-analysis", "ss-configs");
    let with = |configs: &[&str]| StringStabilityParams {
        configs: configs.iter().map(|c| c.to_string()).collect(),
        duration_s: 40.0,
        points: 20,
        ..StringStabilityParams::default()
    };
    let too_long = format!("-{}", "A".repeat(64));
    let cases = [
        (with(&["-AA", "-"]), "configs"),
        (with(&["-AA", "PAA"]), "configs"),
        (with(&["-AA", "-PL", "-AA"]), "configs"),
        (with(&["-AA", &too_long]), "configs"),
    ];
    for (params, _) in &cases {
        let err = params.validate().unwrap_err();
        assert_eq!(err.path.to_string(), "configs", "{err}");
    }
    assert_rejected(dir.path(), cases, stability_report::run);
    // the limit itself is fine
    with(&["-A", "-AA"]).validate().unwrap();
    StringStabilityParams {
        duration_s: 30.0,
        ..StringStabilityParams::default()
    }
    .validate()
    .unwrap();
}

/// A slice small enough for debug builds: N = 5 over PLG (81 configurations).
fn slice(limit: u64) -> ExhaustiveParams {
    ExhaustiveParams {
        n: 5,
        limit: Some(limit),
        threads: Some(2),
        chunk: 15,
        top: 3,
        sample: 3,
        refine: 1,
        refine_starts: 1,
        ..ExhaustiveParams::default()
    }
}

/// The files of a search folder, with the wall-clock parts masked: the checkpoint's
/// `screen_seconds` and the summary's timing lines.
fn contents(dir: &Path) -> Vec<(String, String)> {
    let mut files: Vec<(String, String)> = fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            let text = fs::read_to_string(e.path()).unwrap();
            let text = if name == "checkpoint.json" {
                let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
                v["screen_seconds"] = serde_json::Value::Null;
                v.to_string()
            } else {
                text.lines()
                    .filter(|l| {
                        !(l.starts_with("N = ")
                            || l.starts_with("screen")
                            || l.contains(" s of simulation")
                            || l.contains("(local search:"))
                    })
                    .collect::<Vec<_>>()
                    .join("\n")
            };
            (name, text)
        })
        .collect();
    files.sort();
    files
}

#[test]
fn exhaustive_slice_is_resumable_and_identical_in_two_halves() {
    let screen_only = |limit| ExhaustiveParams {
        no_sim: true,
        ..slice(limit)
    };
    let whole = TempDir::new("experiments-analysis", "ex-whole");
    let halves = TempDir::new("experiments-analysis", "ex-halves");
    let first = exhaustive::run(&screen_only(40), whole.path()).unwrap();
    assert_eq!(
        (first.total, first.screened, first.screened_this_run),
        (81, 40, 40)
    );
    assert_eq!(first.top_delta_a.len(), 3);
    assert!(first
        .top_delta_a
        .windows(2)
        .all(|w| w[0].predicted <= w[1].predicted));
    let once = contents(whole.path());
    let names: Vec<&str> = once.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["checkpoint.json", "summary.txt"]);
    // a rerun of the same slice resumes at its end: nothing more to screen, same files
    let again = exhaustive::run(&screen_only(40), whole.path()).unwrap();
    assert_eq!(again.screened_this_run, 0);
    assert!(again.text.starts_with("resuming at configuration 40 of 81"));
    assert_eq!(again.top_delta_a, first.top_delta_a);
    assert_eq!(again.top_delta_d, first.top_delta_d);
    assert_eq!(contents(whole.path()), once);
    // the same slice in two halves
    let half = exhaustive::run(&screen_only(20), halves.path()).unwrap();
    assert_eq!(half.screened, 20);
    let rest = exhaustive::run(&screen_only(40), halves.path()).unwrap();
    assert_eq!(rest.screened_this_run, 20);
    assert_eq!(rest.top_delta_a, first.top_delta_a);
    assert_eq!(rest.top_delta_d, first.top_delta_d);
    assert_eq!(contents(halves.path()), once);
}

#[test]
fn exhaustive_slice_simulates_the_worst_and_the_sample() {
    let dir = TempDir::new("experiments-analysis", "ex-sim");
    let outcome = exhaustive::run(&slice(20), dir.path()).unwrap();
    let files = contents(dir.path());
    let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "checkpoint.json",
            "sample_braking.csv",
            "sample_sinusoidal.csv",
            "summary.txt",
            "top_braking.csv",
            "top_sinusoidal.csv"
        ]
    );
    let top: std::collections::BTreeSet<u64> = outcome
        .top_delta_a
        .iter()
        .chain(&outcome.top_delta_d)
        .map(|r| r.index)
        .collect();
    for (name, text) in &files {
        if let Some(set) = name.strip_suffix(".csv") {
            let rows = text.lines().count() - 1;
            let expected = if set.starts_with("top") { top.len() } else { 3 };
            assert_eq!(rows, expected, "{name}");
        }
    }
    let summary = fs::read_to_string(dir.path().join("summary.txt")).unwrap();
    assert_eq!(summary, outcome.summary);
    assert!(summary.contains("refined"));
    assert!(outcome.text.ends_with(&format!(
        "wrote {}\n",
        dir.path().join("summary.txt").display()
    )));
}

#[test]
fn exhaustive_refuses_a_checkpoint_of_another_search() {
    let dir = TempDir::new("experiments-analysis", "ex-other");
    let screen_only = ExhaustiveParams {
        no_sim: true,
        ..slice(30)
    };
    exhaustive::run(&screen_only, dir.path()).unwrap();
    let other = ExhaustiveParams {
        n: 4,
        ..screen_only.clone()
    };
    let err = exhaustive::run(&other, dir.path()).unwrap_err();
    assert!(matches!(
        err,
        mixplat::experiments::ExperimentError::CheckpointMismatch { n: 5, .. }
    ));
    // `fresh` starts over
    let fresh = exhaustive::run(
        &ExhaustiveParams {
            fresh: true,
            ..other
        },
        dir.path(),
    )
    .unwrap();
    assert_eq!((fresh.total, fresh.screened), (27, 27));
}

#[test]
fn exhaustive_rejects_bad_params_by_field_and_writes_nothing() {
    let dir = TempDir::new("experiments-analysis", "ex-bad");
    let d = || slice(10);
    let cases = [
        (ExhaustiveParams { n: 0, ..d() }, "n"),
        (ExhaustiveParams { n: 64, ..d() }, "n"),
        (
            ExhaustiveParams {
                alphabet: "PA-".into(),
                ..d()
            },
            "alphabet",
        ),
        (
            ExhaustiveParams {
                alphabet: String::new(),
                ..d()
            },
            "alphabet",
        ),
        (
            ExhaustiveParams {
                limit: Some(0),
                ..d()
            },
            "limit",
        ),
        (
            ExhaustiveParams {
                threads: Some(0),
                ..d()
            },
            "threads",
        ),
        (ExhaustiveParams { chunk: 0, ..d() }, "chunk"),
        (ExhaustiveParams { top: 0, ..d() }, "top"),
        (ExhaustiveParams { sample: 0, ..d() }, "sample"),
        // used to panic ("capacity overflow") or allocate per rayon split
        (
            ExhaustiveParams {
                top: usize::MAX,
                ..d()
            },
            "top",
        ),
        (
            ExhaustiveParams {
                top: 100_000_000_000,
                ..d()
            },
            "top",
        ),
        (
            ExhaustiveParams {
                top: exhaustive::MAX_TOP + 1,
                ..d()
            },
            "top",
        ),
        (
            ExhaustiveParams {
                sample: exhaustive::MAX_SAMPLE + 1,
                ..d()
            },
            "sample",
        ),
        // one configuration, but more vehicles than a platoon may have
        (
            ExhaustiveParams {
                n: 2000,
                alphabet: "P".into(),
                ..d()
            },
            "n",
        ),
        (
            ExhaustiveParams {
                n: 65,
                alphabet: "P".into(),
                ..d()
            },
            "n",
        ),
    ];
    assert_rejected(dir.path(), cases, exhaustive::run);
    // the limits themselves are fine
    for ok in [
        ExhaustiveParams {
            n: 64,
            alphabet: "P".into(),
            ..d()
        },
        ExhaustiveParams {
            top: exhaustive::MAX_TOP,
            sample: exhaustive::MAX_SAMPLE,
            ..d()
        },
    ] {
        ok.validate().unwrap();
    }
}

/// A rerun with a smaller `top` into a folder whose screen is complete simulates the
/// new `top` lists, exactly as a fresh run with that `top` does (not the checkpoint's
/// longer lists).
#[test]
fn exhaustive_rerun_with_a_smaller_top_simulates_the_new_top_lists() {
    let params = |top| ExhaustiveParams {
        top,
        sample: 1,
        refine: 0,
        limit: None,
        ..slice(81)
    };
    let resumed = TempDir::new("experiments-analysis", "ex-top-resumed");
    let fresh = TempDir::new("experiments-analysis", "ex-top-fresh");
    exhaustive::run(&params(5), resumed.path()).unwrap();
    let again = exhaustive::run(&params(1), resumed.path()).unwrap();
    assert_eq!(again.screened_this_run, 0);
    let once = exhaustive::run(&params(1), fresh.path()).unwrap();
    assert_eq!(again.top_delta_a, once.top_delta_a);
    assert_eq!(again.top_delta_d, once.top_delta_d);
    let without_checkpoint = |dir: &Path| -> Vec<(String, String)> {
        contents(dir)
            .into_iter()
            .filter(|(name, _)| name != "checkpoint.json")
            .collect()
    };
    let files = without_checkpoint(fresh.path());
    assert_eq!(without_checkpoint(resumed.path()), files);
    let distinct: std::collections::BTreeSet<u64> = once
        .top_delta_a
        .iter()
        .chain(&once.top_delta_d)
        .map(|r| r.index)
        .collect();
    for (name, text) in &files {
        if name.starts_with("top_") {
            assert_eq!(text.lines().count() - 1, distinct.len(), "{name}");
        }
    }
}

/// Only a missing checkpoint starts a fresh search: one that cannot be read or parsed
/// is an error, and nothing is written.
#[test]
fn exhaustive_reports_an_unreadable_checkpoint_and_writes_nothing() {
    let screen_only = ExhaustiveParams {
        no_sim: true,
        ..slice(30)
    };
    // a directory where the checkpoint should be
    let dir = TempDir::new("experiments-analysis", "ex-ckpt-dir");
    fs::create_dir_all(dir.path().join("checkpoint.json")).unwrap();
    let err = exhaustive::run(&screen_only, dir.path()).unwrap_err();
    assert!(
        matches!(
            err,
            mixplat::experiments::ExperimentError::Checkpoint { .. }
        ),
        "{err}"
    );
    let names: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["checkpoint.json"]);
    assert!(dir.path().join("checkpoint.json").is_dir());
    // unparsable JSON
    let bad = TempDir::new("experiments-analysis", "ex-ckpt-bad");
    fs::create_dir_all(bad.path()).unwrap();
    fs::write(bad.path().join("checkpoint.json"), "{not json").unwrap();
    let err = exhaustive::run(&screen_only, bad.path()).unwrap_err();
    assert!(
        matches!(
            err,
            mixplat::experiments::ExperimentError::Checkpoint { .. }
        ),
        "{err}"
    );
    let names: Vec<String> = fs::read_dir(bad.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["checkpoint.json"]);
    assert_eq!(
        fs::read_to_string(bad.path().join("checkpoint.json")).unwrap(),
        "{not json"
    );
}
