//! Golden digests: the bytes of the CSV outputs of one platoon study and two ring runs
//! (automated traffic, human drivers).
//!
//! Refactors must leave every output byte-identical; these digests (size and SHA-256 of
//! each CSV) prove it at every commit. A change that is *meant* to change the numbers
//! re-mints them with
//!
//! ```text
//! MIXPLAT_REMINT_GOLDEN=1 cargo test --test integration golden -- --nocapture
//! ```
//!
//! which prints the new table instead of checking it; paste it below and say in the
//! commit (and in `docs/validation.md`) why the numbers moved.

use std::fs;
use std::path::Path;

use sha2::{Digest, Sha256};

use crate::common::{mixplat_ok, TempDir};

/// A braking study (N = 4, four configurations and their baselines) over a lossy,
/// delayed channel with egoLeader election, so beacons, the channel streams, the
/// controllers and the metrics all reach the bytes.
const PLATOON_STUDY: &str = r#"
kind = "braking"
configs = ["-PLP", "-GGL", "-AGP", "-LPG"]
cruise_speed_kmh = 90.0
seed = 7
[scenario]
deceleration = 6.0
max_duration_s = 12.0
[channel.loss]
model = "bernoulli"
loss = 0.2
[channel.delay]
model = "uniform_jitter"
min_s = 0.0
max_s = 0.03
[output]
csv = true
svg = false
trace = true
"#;

/// One ring run: ACC vehicles and mixed platoons on a 3-lane ring with MOBIL lane changes
/// (pinned: the default is LC2013) and a lossy channel, with its per-step trace.
const RING_RUN: &str = r#"
kind = "ring"
length_m = 900.0
density_per_km = 30.0
composition = "mix"
n = 4
r = 0.5
seed = 5
warmup_s = 5.0
measure_s = 10.0
dt_s = 0.1
[lane_change]
model = "mobil"
[channel.loss]
model = "bernoulli"
loss = 0.2
[output]
trace = true
"#;

/// One ring run of human drivers (EIDM, estimation and driving errors on) with the default
/// lane changes (LC2013; the warm-up is long enough for them), with its per-step trace.
const HUMAN_RING_RUN: &str = r#"
kind = "ring"
length_m = 900.0
density_per_km = 20.0
composition = "eidm"
seed = 3
warmup_s = 30.0
measure_s = 10.0
dt_s = 0.1
[output]
trace = true
"#;

/// (file, size in bytes, SHA-256) of the platoon study's CSVs.
const PLATOON_GOLDEN: &[(&str, usize, &str)] = &[
    (
        "configs.csv",
        479,
        "c3134a4496fd802f1826e09e75afc84b28f9aede65e3275881bf252b789a956b",
    ),
    (
        "trace_-AGP.csv",
        278091,
        "93b841bfd1b3ceaa95cba3b717dd8beea3d943fad4214ed2526fd3a61868255e",
    ),
    (
        "trace_-GGL.csv",
        342458,
        "e81bd34379ba0cfc0a9765004edadf46258a6ee2e0e820436fb837640d3a0146",
    ),
    (
        "trace_-LPG.csv",
        234033,
        "ca61a2d0839bafe839d8e2d501c26ef7af53c3150af86b55fa7aef39c537e6c2",
    ),
    (
        "trace_-PLP.csv",
        234157,
        "783eadf188c3f17473206fd03be03f08ee49f1f00393baf03d82157d3722e497",
    ),
    (
        "vehicles.csv",
        1673,
        "290108f51d1c777088dc9b6cbdc664493aff98962da2c66f32423c0d11fbd481",
    ),
];

/// (file, size in bytes, SHA-256) of the ring run's CSVs.
const RING_GOLDEN: &[(&str, usize, &str)] = &[
    (
        "runs.csv",
        500,
        "8502c80de4850abd177df24f4a188bfee3cc5189c4c2e20cec55e4ecfc7a0c61",
    ),
    (
        "trace.csv",
        381776,
        "a4ac48d3af7d20e7e56b8c5fe124480c64de675d54dadfcb03cd06e9127692d4",
    ),
    (
        "volatility.csv",
        1105,
        "278d8c9814550db68f2590bdeb95ec35dc7bfe4aee2c5a9e46152f7934a13d0a",
    ),
];

/// Runs `mixplat run` on `toml` and returns (name, size, digest) of every CSV written,
/// sorted by name.
fn digests(tag: &str, toml: &str) -> Vec<(String, usize, String)> {
    let dir = TempDir::new("golden", tag);
    fs::create_dir_all(dir.path()).unwrap();
    let file = dir.path().join(format!("{tag}.toml"));
    fs::write(&file, toml).unwrap();
    let out = dir.path().join("out");
    mixplat_ok(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let mut rows: Vec<(String, usize, String)> = fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .map(|p| digest_of(&p))
        .collect();
    rows.sort();
    rows
}

fn digest_of(path: &Path) -> (String, usize, String) {
    let bytes = fs::read(path).unwrap();
    let hex = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<String>();
    (
        path.file_name().unwrap().to_string_lossy().into_owned(),
        bytes.len(),
        hex,
    )
}

#[track_caller]
fn check(tag: &str, toml: &str, golden: &[(&str, usize, &str)]) {
    let got = digests(tag, toml);
    if std::env::var_os("MIXPLAT_REMINT_GOLDEN").is_some() {
        println!("{tag}:");
        for (name, size, hex) in &got {
            println!("    (\"{name}\", {size}, \"{hex}\"),");
        }
        return;
    }
    let want: Vec<(String, usize, String)> = golden
        .iter()
        .map(|(n, s, h)| (n.to_string(), *s, h.to_string()))
        .collect();
    assert_eq!(
        got, want,
        "{tag}: the output bytes changed (see this file's docs to re-mint)"
    );
}

/// (file, size in bytes, SHA-256) of the human ring run's CSVs.
const HUMAN_RING_GOLDEN: &[(&str, usize, &str)] = &[
    (
        "runs.csv",
        480,
        "ad83ca707f05eff2526165cf861bda063ecddeb7b9e4b736dd326f1611ed1896",
    ),
    (
        "trace.csv",
        746190,
        "c63df702e1e41996c8e7255ddd7e3ec435bbddaa48ca923a8f87d8b44604c44b",
    ),
    (
        "volatility.csv",
        730,
        "eb16bd13bc93a0c3ecd807b2916633945d98e93bd218039b3bf27e24c10e787d",
    ),
];

#[test]
fn platoon_study_outputs_match_their_golden_digests() {
    check("platoon", PLATOON_STUDY, PLATOON_GOLDEN);
}

#[test]
fn ring_run_outputs_match_their_golden_digests() {
    check("ring", RING_RUN, RING_GOLDEN);
}

#[test]
fn human_ring_run_outputs_match_their_golden_digests() {
    check("human_ring", HUMAN_RING_RUN, HUMAN_RING_GOLDEN);
}
