//! `--set KEY=VALUE`: a file's keys overridden from the command line, validated like the
//! file's own keys, and `validate --resolved` printing the result as a loadable file.

use std::fs;
use std::path::Path;

use mixplat::config_file::{load_file, load_file_with, Override, ScenarioFile};

use crate::common::{mixplat_fails, mixplat_ok, scenario, TempDir};

fn set(arguments: &[&str]) -> Vec<Override> {
    arguments.iter().map(|a| a.parse().unwrap()).collect()
}

/// A copy of a shipped file under its own name in `dir`, with `edits` (old, new) made
/// by hand.
fn edited_copy(dir: &Path, name: &str, edits: &[(&str, &str)]) -> String {
    let mut text = fs::read_to_string(scenario(name)).unwrap();
    for (old, new) in edits {
        assert!(text.contains(old), "{name} has no `{old}`");
        text = text.replace(old, new);
    }
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_owned()
}

/// A ring campaign shortened with `--set warmup_s=30 --set grid.seeds=[1]` is the file
/// edited by hand: the same resolved file, a third of the runs.
#[test]
fn a_ring_campaign_is_shortened_without_copying_it() {
    let dir = TempDir::new("overrides", "ring");
    fs::create_dir_all(dir.path()).unwrap();
    let name = "ring_volatility.toml";
    let by_hand = edited_copy(
        dir.path(),
        name,
        &[
            ("dt_s = 0.05", "dt_s = 0.05\nwarmup_s = 30"),
            ("seeds = [1, 2, 3]", "seeds = [1]"),
        ],
    );
    let file = scenario(name);
    let file = file.to_str().unwrap();
    let overridden = mixplat_ok(&[
        "validate",
        file,
        "--resolved",
        "--set",
        "warmup_s=30",
        "--set",
        "grid.seeds=[1]",
    ]);
    assert_eq!(
        overridden,
        mixplat_ok(&["validate", "--resolved", &by_hand])
    );
    let (Ok(ScenarioFile::Ring(full)), Ok(ScenarioFile::Ring(short))) = (
        load_file(&scenario(name)),
        load_file_with(&scenario(name), &set(&["warmup_s=30", "grid.seeds=[1]"])),
    ) else {
        panic!("ring files");
    };
    assert_eq!(short.campaign.jobs.len() * 3, full.campaign.jobs.len());
    assert_eq!(full.campaign.base.warmup_s, 300.0);
    assert_eq!(short.campaign.base.warmup_s, 30.0);
    // a ring campaign's seeds are a key of its grid: the top-level guess points there
    let out = crate::common::mixplat(&["validate", file, "--set", "seeds=[1]"]);
    let e = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{e}");
    assert!(
        e.contains(&format!(
            "FAIL {file}: --set seeds=[1]: unknown key `seeds` (did you mean `grid.seeds`?)"
        )),
        "{e}"
    );
}

/// `run` and `sweep` run the overridden file: the same bytes as the file edited by hand.
#[test]
fn run_and_sweep_run_the_overridden_file() {
    let dir = TempDir::new("overrides", "run");
    fs::create_dir_all(dir.path()).unwrap();
    let out = |tag: &str| dir.path().join(tag).to_str().unwrap().to_owned();
    let by_hand = edited_copy(
        dir.path(),
        "smoke.toml",
        &[(
            "kind = \"braking\"",
            "kind = \"braking\"\ncruise_speed_kmh = 90",
        )],
    );
    mixplat_ok(&["run", &by_hand, "--out", &out("hand")]);
    let smoke = scenario("smoke.toml");
    let set = ["--set", "cruise_speed_kmh=90"];
    mixplat_ok(
        &[
            &["run", smoke.to_str().unwrap(), "--out", &out("set")],
            &set[..],
        ]
        .concat(),
    );
    for csv in ["configs.csv", "vehicles.csv"] {
        let read = |tag: &str| fs::read(dir.path().join(tag).join(csv)).unwrap();
        assert_eq!(read("hand"), read("set"), "{csv}");
    }
    // 90 km/h is not the default 100 km/h: the override reached the runs
    mixplat_ok(&["run", smoke.to_str().unwrap(), "--out", &out("default")]);
    let configs = |tag: &str| fs::read(dir.path().join(tag).join("configs.csv")).unwrap();
    assert_ne!(configs("default"), configs("set"));

    let ring = scenario("ring_smoke.toml");
    let ring = ring.to_str().unwrap();
    mixplat_ok(&[
        "sweep",
        ring,
        "--quiet",
        "--out",
        &out("ring"),
        "--set",
        "grid.seeds=[2]",
        "--set",
        "warmup_s=2",
    ]);
    let runs = fs::read_to_string(dir.path().join("ring").join("runs.csv")).unwrap();
    let mut lines = runs.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let seed = header.iter().position(|c| *c == "seed").unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // acc and P at one density, seed 2 only
    assert_eq!(rows.len(), 2, "{runs}");
    assert!(rows.iter().all(|r| r[seed] == "2"), "{runs}");
}

/// A bad value names the key and the `--set` argument, not a line of the file.
#[test]
fn a_bad_override_names_its_key_and_argument() {
    let ring = scenario("ring_smoke.toml");
    let ring = ring.to_str().unwrap();
    let out = mixplat_ok(&["validate", ring]);
    assert!(out.starts_with("ok"), "{out}");
    let stdout = |args: &[&str]| {
        let out = crate::common::mixplat(args);
        assert!(!out.status.success(), "{args:?} succeeded");
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let e = stdout(&["validate", ring, "--set", "warmup_s=abc"]);
    assert!(
        e.contains(&format!(
            "{ring}: --set warmup_s=abc: `warmup_s`: invalid type: string \"abc\", expected a number"
        )),
        "{e}"
    );
    let e = stdout(&["validate", ring, "--set", "measure_s=-1"]);
    assert!(
        e.contains(&format!(
            "{ring}: --set measure_s=-1: invalid `measure_s` = -1"
        )),
        "{e}"
    );
    // a key below a value, and an argument that is no KEY=VALUE
    let e = stdout(&["validate", ring, "--set", "dt_s.x=1"]);
    assert!(
        e.contains("--set dt_s.x=1: `dt_s` is a value in the file"),
        "{e}"
    );
    let e = mixplat_fails(&["validate", ring, "--set", "warmup_s"]);
    assert!(e.contains("--set warmup_s: expected KEY=VALUE"), "{e}");
}

/// An unknown key in an override is refused with the message a file gets for it.
#[test]
fn an_unknown_overridden_key_gets_the_files_did_you_mean() {
    let dir = TempDir::new("overrides", "unknown");
    fs::create_dir_all(dir.path()).unwrap();
    for (name, key, table, expected) in [
        ("ring_smoke.toml", "warmup", "", "did you mean `warmup_s`?"),
        (
            "smoke.toml",
            "headway",
            "controllers.acc",
            "did you mean `headway_s`?",
        ),
    ] {
        let dotted = if table.is_empty() {
            key.to_owned()
        } else {
            format!("{table}.{key}")
        };
        let text = fs::read_to_string(scenario(name)).unwrap();
        // a top-level key as the file's first line, a table's key in that table, last
        let in_file = dir.path().join(name);
        let (written, line) = if table.is_empty() {
            (format!("{key} = 1.5\n{text}"), 1)
        } else {
            let lines = text.lines().count();
            (format!("{text}\n[{table}]\n{key} = 1.5\n"), lines + 3)
        };
        fs::write(&in_file, written).unwrap();
        let from_file = load_file(&in_file).unwrap_err().to_string();
        let file_prefix = format!("{}:{line}:", in_file.display());
        assert!(from_file.starts_with(&file_prefix), "{from_file}");
        let shipped = scenario(name);
        let argument = format!("{dotted}=1.5");
        let from_set = load_file_with(&shipped, &set(&[&argument]))
            .unwrap_err()
            .to_string();
        let set_prefix = format!("{}: --set {argument}: ", shipped.display());
        assert!(from_set.starts_with(&set_prefix), "{from_set}");
        let message = from_set.strip_prefix(&set_prefix).unwrap();
        assert!(
            from_file.ends_with(&format!(" {message}")),
            "{from_file} / {from_set}"
        );
        assert!(message.contains(expected), "{message}");
    }
}
