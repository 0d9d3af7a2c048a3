//! The one rerun policy, at every entry point: the same job in the same folder resumes
//! (or writes the same bytes again), another job is refused with a message naming
//! `--fresh` and the folder untouched, `--fresh` starts over removing only what the
//! earlier job wrote.

use std::fs;
use std::path::{Path, PathBuf};

use mixplat::campaign::CampaignError;
use mixplat::cli::ring::{RingArgs, RingDefaults};
use mixplat::cli::{run_single_platoon_example, CommArg, RerunArgs, SinglePlatoonArgs};
use mixplat::ring::RingSetup;
use mixplat::ScenarioKind;

use crate::common::{mixplat_fails, mixplat_ok, TempDir};

/// Writes `text` as `name` in `dir`; returns its path as a string.
fn file(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_owned()
}

/// A file of the user's in the output folder, which no rerun may remove.
fn users_file(out: &Path) -> PathBuf {
    fs::create_dir_all(out).unwrap();
    let path = out.join("notes.txt");
    fs::write(&path, "mine").unwrap();
    path
}

/// The policy for one `mixplat` command on two versions of a file (`first`, `second`,
/// another job): same → ok (and `again` holds in its stdout), other → refused naming
/// `--fresh` with `witness` left as it was, `--fresh` → ok and `witness` rewritten, the
/// user's file kept.
fn check_command(command: &str, first: &str, second: &str, out: &Path, witness: &str, again: &str) {
    let o = out.to_str().unwrap();
    mixplat_ok(&[command, first, "--out", o]);
    let notes = users_file(out);
    let before = fs::read(out.join(witness)).unwrap();
    let rerun = mixplat_ok(&[command, first, "--out", o]);
    assert!(rerun.contains(again), "{command} {first} again:\n{rerun}");
    assert_eq!(fs::read(out.join(witness)).unwrap(), before);
    let refused = mixplat_fails(&[command, second, "--out", o]);
    assert!(refused.contains("--fresh"), "{refused}");
    assert_eq!(fs::read(out.join(witness)).unwrap(), before, "untouched");
    mixplat_ok(&[command, second, "--out", o, "--fresh"]);
    assert_ne!(fs::read(out.join(witness)).unwrap(), before, "rewritten");
    assert!(notes.exists(), "the user's file stays");
    // and the second job now resumes in its turn
    mixplat_ok(&[command, second, "--out", o]);
}

#[test]
fn run_on_a_platoon_file() {
    let dir = TempDir::new("rerun", "run-platoon");
    fs::create_dir_all(dir.path()).unwrap();
    let text = "kind = \"braking\"\nconfigs = [\"-PL\"]\n[output]\nsvg = false\n";
    let first = file(dir.path(), "a.toml", text);
    let second = file(dir.path(), "b.toml", &text.replace("-PL", "-LP"));
    let out = dir.path().join("out");
    check_command("run", &first, &second, &out, "configs.csv", "wrote");
    // --fresh removed the first run's files it does not write itself: none here, but the
    // manifest names the second run's
    let manifest = fs::read_to_string(out.join("run.json")).unwrap();
    assert!(manifest.contains("configs.csv") && !manifest.contains("notes.txt"));
}

#[test]
fn run_on_a_library_experiment_file() {
    let dir = TempDir::new("rerun", "run-named");
    fs::create_dir_all(dir.path()).unwrap();
    let text = "kind = \"string_stability\"\nconfigs = [\"-LL\"]\nduration_s = 40.0\npoints = 20\n";
    let first = file(dir.path(), "a.toml", text);
    let second = file(dir.path(), "b.toml", &text.replace("-LL", "-PP"));
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    mixplat_ok(&["run", &first, "--out", o]);
    let written: Vec<String> = fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(written.iter().any(|f| f.ends_with(".svg")), "{written:?}");
    let notes = users_file(&out);
    mixplat_ok(&["run", &first, "--out", o]);
    assert!(mixplat_fails(&["run", &second, "--out", o]).contains("--fresh"));
    mixplat_ok(&["run", &second, "--out", o, "--fresh"]);
    assert!(notes.exists());
    let manifest = fs::read_to_string(out.join("run.json")).unwrap();
    assert!(manifest.contains("string_stability"), "{manifest}");
}

#[test]
fn sweep_on_a_campaign_file() {
    let dir = TempDir::new("rerun", "sweep");
    fs::create_dir_all(dir.path()).unwrap();
    let text = fs::read_to_string("scenarios/smoke_sweep.toml").unwrap();
    let first = file(dir.path(), "a.toml", &text);
    let second = file(
        dir.path(),
        "b.toml",
        &text.replace("seeds = [1, 2]", "seeds = [3, 4]"),
    );
    let out = dir.path().join("out");
    check_command(
        "sweep",
        &first,
        &second,
        &out,
        "configs.csv",
        "(0 computed, 4 reused)",
    );
    // the fresh start recomputed everything, and a shard may not clear a folder
    let o = out.to_str().unwrap();
    let err = mixplat_fails(&["sweep", &second, "--out", o, "--fresh", "--shard", "1/2"]);
    assert!(err.contains("--shard"), "{err}");
    // the old flag is still accepted and changes nothing
    let resumed = mixplat_ok(&["sweep", &second, "--out", o, "--resume"]);
    assert!(resumed.contains("(0 computed, 4 reused)"), "{resumed}");
}

#[test]
fn run_on_a_ring_file_and_sweep_on_a_ring_campaign() {
    let dir = TempDir::new("rerun", "ring");
    fs::create_dir_all(dir.path()).unwrap();
    let single = "kind = \"ring\"\nlength_m = 600.0\ndensity_per_km = 20.0\ncomposition = \"acc\"\nwarmup_s = 2.0\nmeasure_s = 4.0\ndt_s = 0.1\n";
    let first = file(dir.path(), "a.toml", single);
    let second = file(dir.path(), "b.toml", &single.replace("20.0", "25.0"));
    let out = dir.path().join("single");
    check_command(
        "run",
        &first,
        &second,
        &out,
        "runs.csv",
        "(0 computed, 1 reused)",
    );
    let text = fs::read_to_string("scenarios/ring_smoke.toml").unwrap();
    let first = file(dir.path(), "c.toml", &text);
    let second = file(
        dir.path(),
        "d.toml",
        &text.replace("seeds = [1, 2]", "seeds = [3]"),
    );
    let out = dir.path().join("campaign");
    check_command("sweep", &first, &second, &out, "runs.csv", "0 computed");
}

fn platoon_args(out: &Path, configs: &str, fresh: bool) -> SinglePlatoonArgs {
    SinglePlatoonArgs {
        out: Some(out.to_path_buf()),
        rerun: RerunArgs { fresh },
        seed: 1,
        comm: CommArg::Plexe,
        beacon_offsets: None,
        alphabet: "PL".into(),
        configs: Some(vec![configs.into()]),
        n: 3,
        no_election: false,
        settle: 5.0,
    }
}

/// The single-platoon examples' shared flags (`braking_4cars`, `sinusoidal_4cars`).
#[test]
fn the_single_platoon_examples_flags() {
    let dir = TempDir::new("rerun", "example-platoon");
    let out = dir.path().join("out");
    let run = |configs: &str, fresh: bool| {
        run_single_platoon_example(
            ScenarioKind::Braking,
            "braking_4cars",
            &platoon_args(&out, configs, fresh),
        )
    };
    run("-PL", false).unwrap();
    let notes = users_file(&out);
    let before = fs::read(out.join("configs.csv")).unwrap();
    run("-PL", false).unwrap();
    assert_eq!(fs::read(out.join("configs.csv")).unwrap(), before);
    let e = run("-LP", false).unwrap_err().to_string();
    assert!(e.contains("--fresh"), "{e}");
    assert_eq!(fs::read(out.join("configs.csv")).unwrap(), before);
    run("-LP", true).unwrap();
    assert_ne!(fs::read(out.join("configs.csv")).unwrap(), before);
    assert!(notes.exists());
}

/// The ring examples' shared flags (`ring_throughput`, `ring_volatility`,
/// `ring_campaign`): `--fresh` reaches the campaign engine.
#[test]
fn the_ring_examples_flags() {
    let dir = TempDir::new("rerun", "example-ring");
    let base = RingSetup {
        length_m: 600.0,
        warmup_s: 2.0,
        measure_s: 4.0,
        dt_s: 0.1,
        ..RingSetup::default()
    };
    let defaults = RingDefaults {
        densities: vec![20.0],
        compositions: vec!["acc".into()],
        n: vec![4],
        r: vec![0.5],
        seeds: vec![1],
        base,
    };
    let args = |seeds: &str, fresh: bool| RingArgs {
        out: Some(dir.path().to_path_buf()),
        seeds: Some(seeds.into()),
        rerun: RerunArgs { fresh },
        quiet: true,
        densities: None,
        compositions: None,
        n: None,
        r: None,
        warmup: None,
        measure: None,
        dt: None,
        length: None,
        start: None,
        lane_change: None,
        threads: None,
        shard: None,
        chunk: None,
        merge: None,
    };
    let run = |seeds: &str, fresh: bool| {
        let a = args(seeds, fresh);
        let options = mixplat::campaign::SweepOptions {
            progress: false,
            ..a.options()
        };
        mixplat::campaign::ring::run_campaign(&a.campaign(&defaults).unwrap(), dir.path(), &options)
    };
    assert_eq!(run("1", false).unwrap().chunks_computed, 1);
    assert_eq!(run("1", false).unwrap().chunks_reused, 1);
    assert!(matches!(
        run("2", false),
        Err(CampaignError::DifferentJobs { .. })
    ));
    let fresh = run("2", true).unwrap();
    assert_eq!((fresh.chunks_computed, fresh.chunks_reused), (1, 0));
}

/// An `--out` that is a file is named as such, for a study and a campaign alike.
#[test]
fn an_output_folder_that_is_a_file_is_named_as_such() {
    let dir = TempDir::new("rerun", "a-file");
    fs::create_dir_all(dir.path()).unwrap();
    let out = file(dir.path(), "afile", "not a folder");
    for (command, f) in [
        ("run", "scenarios/smoke.toml"),
        ("sweep", "scenarios/smoke_sweep.toml"),
    ] {
        let e = mixplat_fails(&[command, f, "--out", &out]);
        assert!(e.contains("is a file: choose another --out"), "{e}");
    }
    assert_eq!(fs::read_to_string(&out).unwrap(), "not a folder");
}
