//! The `mixplat` command line and its TOML files: the shipped scenarios load,
//! `mixplat run` reproduces the examples byte for byte, errors are friendly, and 2,000
//! seeded random mutations of valid files never panic.

use std::fs;
use std::path::{Path, PathBuf};

use clap::Parser;
use mixplat::campaign::sweep::run_sweep;
use mixplat::cli::{run_single_platoon_example, SinglePlatoonArgs};
use mixplat::config_file::{
    load_file, parse_str, run_experiment, worst_cases_csv, ConfigFileError, Experiment,
    NamedExperiment, ScenarioFile,
};
use mixplat::experiments::exhaustive::{self, ExhaustiveParams};
use mixplat::experiments::stability_report::{self, StringStabilityParams};
use mixplat::experiments::{
    run_beacon_loss, run_ego_leader, BeaconLossParams, EgoLeaderParams, ExperimentParams,
};
use mixplat::{PlatoonSetup, ScenarioKind};
use sim_core::rand::RngExt as _;
use sim_core::{RngStreams, SimRng};
use vehicles::topology::{
    homogeneous_configurations, parse_alphabet, sample_configurations, AllConfigurations,
};

use crate::common::{
    assert_rejected, assert_resolved_round_trip, assert_validate_prints_resolved,
    config_error as err, file_names, mixplat, mixplat_fails, mixplat_ok, quiet, scenario,
    shipped_scenarios, TempDir,
};

fn experiment(name: &str) -> Experiment {
    match load_file(&scenario(name)) {
        Ok(ScenarioFile::Experiment(e)) => e,
        other => panic!("{name}: expected an experiment, got {other:?}"),
    }
}

#[test]
fn every_shipped_scenario_loads_and_validates() {
    let names = shipped_scenarios();
    for required in [
        "braking_4cars.toml",
        "sinusoidal_4cars.toml",
        "smoke.toml",
        "smoke_sweep.toml",
        "worst_cases.toml",
        "ring_smoke.toml",
        "ring_throughput.toml",
        "ring_volatility.toml",
        "ring_campaign.toml",
        "leader_profile.toml",
        "ego_leader.toml",
        "beacon_loss.toml",
        "string_stability.toml",
        "exhaustive16.toml",
    ] {
        assert!(names.iter().any(|n| n == required), "missing {required}");
    }
    for name in &names {
        let file = load_file(&scenario(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            file.default_out_dir(),
            Path::new("results").join(name.trim_end_matches(".toml")),
            "{name}: the output folder is named after the file"
        );
    }
}

#[test]
fn experiment_files_match_the_examples_set_ups() {
    for (name, kind) in [
        ("braking_4cars.toml", ScenarioKind::Braking),
        ("sinusoidal_4cars.toml", ScenarioKind::Sinusoidal),
    ] {
        let exp = experiment(name);
        let example = ExampleCli::parse_from(["example"]).args;
        assert_eq!(exp.setup, example.setup(kind), "{name}");
        assert_eq!(exp.configs, example.configurations().unwrap(), "{name}");
        assert!(exp.output.csv && exp.output.svg && !exp.output.trace);
    }
}

/// The examples' command line, for their defaults.
#[derive(Parser)]
struct ExampleCli {
    #[command(flatten)]
    args: SinglePlatoonArgs,
}

#[test]
fn braking_4cars_toml_reproduces_the_example_byte_for_byte() {
    let mine = TempDir::new("cli", "run");
    let theirs = TempDir::new("cli", "example");
    let exp = experiment("braking_4cars.toml");
    let outcome = run_experiment(&exp, mine.path(), false).expect("runs");
    let args = ExampleCli::parse_from([
        "braking_4cars",
        "--out",
        theirs.path().to_str().expect("utf-8 temp dir"),
    ])
    .args;
    let example = run_single_platoon_example(ScenarioKind::Braking, "braking_4cars", &args)
        .expect("example runs");
    assert_eq!(outcome.result, example.result);
    assert_eq!(
        file_names(&outcome.written),
        ["configs.csv", "vehicles.csv", "figure_braking_n4.svg"]
    );
    assert_eq!(file_names(&outcome.written), file_names(&example.written));
    for name in file_names(&outcome.written) {
        let a = fs::read(mine.path().join(&name)).unwrap();
        let b = fs::read(theirs.path().join(&name)).unwrap();
        assert!(a == b, "{name} differs from the example's");
    }
    assert_eq!(
        outcome.table,
        mixplat::output::format_table(&example.result)
    );
}

#[test]
fn smoke_toml_writes_only_what_output_asks_for() {
    let dir = TempDir::new("cli", "smoke");
    let exp = experiment("smoke.toml");
    assert!(!exp.output.svg);
    let outcome = run_experiment(&exp, dir.path(), false).expect("runs");
    assert_eq!(outcome.result.configs.len(), 2);
    let mut files: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    // and the rerun manifest (README, *Running again*)
    assert_eq!(files, ["configs.csv", "run.json", "vehicles.csv"]);
    let direct =
        mixplat::platoon::study::run_study(&PlatoonSetup::new(ScenarioKind::Braking), &exp.configs)
            .expect("study");
    let csv = mixplat::output::configs_csv(&direct.configs).unwrap();
    assert_eq!(
        fs::read_to_string(dir.path().join("configs.csv")).unwrap(),
        csv
    );
}

#[test]
fn worst_cases_toml_is_the_examples_job_list() {
    let Ok(ScenarioFile::Campaign(c)) = load_file(&scenario("worst_cases.toml")) else {
        panic!("a campaign");
    };
    // the worst_cases example's plan: per (scenario, N), the union over PLG then PL
    let mut expected = Vec::new();
    for kind in [ScenarioKind::Sinusoidal, ScenarioKind::Braking] {
        for n in [4, 8, 16] {
            let mut jobs = Vec::new();
            for a in ["PLG", "PL"] {
                let letters = parse_alphabet(a).unwrap();
                let all = AllConfigurations::new(n, &letters);
                let configs: Vec<_> = if all.remaining() <= 10_000 {
                    all.collect()
                } else {
                    // the seeded draw, plus the homogeneous platoons it missed
                    let mut drawn = sample_configurations(n, &letters, 1000, 1);
                    for h in homogeneous_configurations(n, &letters) {
                        if !drawn.contains(&h) {
                            drawn.push(h);
                        }
                    }
                    drawn
                };
                for cfg in configs {
                    if !jobs.contains(&cfg) {
                        jobs.push(cfg);
                    }
                }
            }
            expected.push((PlatoonSetup::new(kind), jobs));
        }
    }
    let groups = c.sweep.groups();
    assert_eq!(groups.len(), expected.len());
    for (g, (setup, jobs)) in groups.iter().zip(&expected) {
        assert_eq!(&g.setup, setup);
        assert_eq!(&g.configs, jobs);
    }
    assert_eq!(c.sweep.chunk_size(), 64);
}

#[test]
fn smoke_sweep_runs_resumes_and_matches_the_studies() {
    let dir = TempDir::new("cli", "sweep");
    let Ok(ScenarioFile::Campaign(campaign)) = load_file(&scenario("smoke_sweep.toml")) else {
        panic!("a campaign");
    };
    let sweep = campaign.sweep.clone();
    assert_eq!(sweep.groups().len(), 4, "2 seeds × 2 comm modes");
    let options = quiet();
    let first = run_sweep(&sweep, dir.path(), &options).unwrap();
    assert!(first.is_complete());
    let rows = first.rows.clone().unwrap();
    assert_eq!(rows.len(), 16);
    let again = run_sweep(&sweep, dir.path(), &options).unwrap();
    assert_eq!(again.chunks_computed, 0);
    assert_eq!(again.rows, first.rows);
    let csv = worst_cases_csv(&campaign, &rows);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "scenario,n,alphabet,criterion,config,delta_a,delta_a_vehicle,delta_d,delta_d_vehicle,eta,seed,comm,election"
    );
    assert_eq!(lines.len(), 1 + 4 * 3, "3 criteria per group:\n{csv}");
    assert!(
        lines[12].starts_with("braking,3,PL,best_eta,") && lines[12].ends_with(",2,perfect,true")
    );
    // each group equals a study of the same set-up
    for (g, chunk) in sweep.groups().iter().zip(rows.chunks(4)) {
        let study = mixplat::platoon::study::run_study(&g.setup, &g.configs).unwrap();
        assert_eq!(study.configs, chunk);
    }
}

#[test]
fn resolved_experiments_and_campaigns_load_back_identically() {
    let names: Vec<String> = shipped_scenarios()
        .into_iter()
        .filter(|n| !n.starts_with("ring_") && !NAMED_FILES.contains(&n.as_str()))
        .collect();
    assert!(names.len() >= 6, "{names:?}");
    for name in &names {
        let file = load_file(&scenario(name)).unwrap();
        let text = assert_resolved_round_trip(&file, name);
        assert!(
            text.contains("[controllers.acc]"),
            "{name}: every table spelled out"
        );
    }
    // a campaign with explicit configurations, varied axes and manoeuvre tables
    let text = "kind = \"campaign\"\nseed = 9\nchunk_size = 3\n[grid]\nscenarios = \
                [\"braking\", \"braking\"]\nconfigs = [\"-PL\", \"-PLG\", \"-GG\"]\nseeds = [2, 1]\n\
                election = [true, false]\n[braking]\ndeceleration = 5.0\n";
    let file = parse_str(text, "explicit.toml").unwrap();
    let resolved = assert_resolved_round_trip(&file, "explicit.toml");
    assert!(resolved.contains("[braking]") && !resolved.contains("[sinusoidal]"));
}

#[test]
fn unknown_keys_name_their_path_and_the_nearest_key() {
    let e = err("kind = \"braking\"\n[controllers.ploeg]\nheadway = 0.5\n");
    assert_eq!(
        e,
        "t.toml:3:1: unknown key `controllers.ploeg.headway` (did you mean `headway_s`?)"
    );
    assert_rejected(
        "kind = \"braking\"\n[scenario]\nheadway_s = 1\n",
        "",
        &[
            "unknown key `scenario.headway_s`",
            "did you mean `controllers.acc.headway_s`?",
        ],
    );
    assert_eq!(
        err("kind = \"sinusoidal\"\nconfig = [\"-PLP\"]\n"),
        "t.toml:2:1: unknown key `config` (did you mean `configs`?)"
    );
    assert_eq!(
        err("kind = \"braking\"\n\n[scenario]\ndeceleraton = 8.0\n"),
        "t.toml:4:1: unknown key `scenario.deceleraton` (did you mean `deceleration`?)"
    );
    assert_rejected(
        "kind = \"campaign\"\n[grid]\nalphabet = [\"PL\"]\n",
        "",
        &["`grid.alphabet`", "`alphabets`"],
    );
    assert_eq!(
        err("kind = \"braking\"\nzzzzzzzzzz = 1\n"),
        "t.toml:2:1: unknown key `zzzzzzzzzz`"
    );
    assert_rejected(
        "kind = \"brakng\"\n",
        "t.toml:1:8: `kind`",
        &["did you mean `braking`?"],
    );
    assert_rejected(
        "kind = \"braking\"\n[comm]\nmode = \"perfekt\"\n",
        "t.toml:3:8: `comm.mode`",
        &["`perfect`"],
    );
}

#[test]
fn out_of_range_values_name_the_field_and_the_range() {
    assert_eq!(
        err("kind = \"braking\"\ncruise_speed_kmh = -5.0\n"),
        "t.toml:2:20: invalid `cruise_speed_kmh` = -5: expected finite and > 0"
    );
    assert_eq!(
        err("kind = \"braking\"\n[controllers.acc]\nheadway_s = nan\n"),
        "t.toml:3:13: invalid `controllers.acc.headway_s` = NaN: expected finite and > 0"
    );
    assert_rejected(
        "kind = \"sinusoidal\"\n[scenario]\nduration_s = 0\n",
        "t.toml:3:14: invalid `scenario.duration_s` = 0",
        &[],
    );
    assert_eq!(
        err("kind = \"braking\"\n[channel.loss]\nmodel = \"bernoulli\"\nloss = 1.5\n"),
        "t.toml:4:8: invalid `channel.loss.loss` = 1.5: expected a probability in [0, 1]"
    );
    assert_rejected(
        "kind = \"braking\"\n[comm]\noffsets = [1, 2]\n",
        "",
        &["`comm.offsets`", "2 offsets given for 4"],
    );
    assert_rejected(
        "kind = \"campaign\"\n[grid]\nscenarios = [\"braking\"]\n[braking]\ndeceleration = -1\n",
        "",
        &["invalid `braking.deceleration` = -1"],
    );
    match parse_str("kind = \"braking\"\nstart_s = -1\n", "t.toml") {
        Err(ConfigFileError::OutOfRange { key, .. }) => assert_eq!(key, "start_s"),
        other => panic!("{other:?}"),
    }
}

/// A validation error names its field by the key path the set-up's own layout gives it
/// (tables and array indices), and the message points at that value in the file.
#[test]
fn nested_and_indexed_fields_point_at_their_value() {
    let cases = [
        (
            "kind = \"braking\"\n[controllers.acc.cc]\ngain = -1\n",
            "t.toml:3:8: invalid `controllers.acc.cc.gain` = -1: expected finite and >= 0",
        ),
        (
            "kind = \"braking\"\n[comm]\noffsets = [1, 20, 3, 4]\n",
            "t.toml:3:15: invalid `comm.offsets[1]` = 20: expected each offset in \
             1..=comm.interval_steps",
        ),
        (
            "kind = \"braking\"\n[channel.delay]\nmodel = \"uniform_jitter\"\nmin_s = 0.02\n\
             max_s = 0.01\n",
            "t.toml:5:9: invalid `channel.delay.max_s` = 0.01: expected >= min_s",
        ),
        (
            "kind = \"ring\"\n[eidm]\naccel = 0\n",
            "t.toml:3:9: invalid `eidm.accel` = 0: expected finite and > 0",
        ),
        (
            "kind = \"ring\"\ncomposition = \"P\"\nr = 1.5\n",
            "t.toml:3:5: invalid `r` = 1.5: expected in [0, 1]",
        ),
    ];
    for (text, message) in cases {
        assert_eq!(err(text), message, "{text}");
    }
}

#[test]
fn schema_errors_carry_line_and_column() {
    // (text, the message's start, what else it says)
    let cases: [(&str, &str, &[&str]); 10] = [
        (
            "kind = \"braking\"\n[scenario\n",
            "t.toml:2:10: TOML syntax error",
            &[],
        ),
        (
            "kind = \"braking\"\nseed = 1.5\n",
            "t.toml:2:8: `seed`: invalid type",
            &[],
        ),
        (
            "kind = \"braking\"\nconfigs = [\"-PLP\", \"-PXP\"]\n",
            "t.toml:2:20: `configs[1]`",
            &["`X` at position 2"],
        ),
        (
            "kind = \"braking\"\nconfigs = []\n",
            "",
            &["`configs`: the list is empty"],
        ),
        (
            "kind = \"braking\"\nalphabet = \"\"\n",
            "",
            &["empty alphabet"],
        ),
        (
            "kind = \"braking\"\nn = 40\n",
            "t.toml:2:5: `n`",
            &["at most 100000"],
        ),
        (
            "[output]\ncsv = true\n",
            "",
            &["missing top-level key `kind`"],
        ),
        (
            "kind = \"ring\"\ndensity_per_km = -3\n",
            "t.toml:2:18: invalid `density_per_km` = -3",
            &[],
        ),
        (
            "kind = \"braking\"\nn = 5\n[output]\ntrace = true\n",
            "t.toml:4:9: `output.trace`",
            &["at most 64"],
        ),
        (
            "kind = \"braking\"\nconfigs = [\"-PLP\"]\nn = 4\n",
            "",
            &["either `configs` or `n`"],
        ),
    ];
    for (text, start, parts) in cases {
        assert_rejected(text, start, parts);
    }
}

/// Values the fuzzer plants: wrong types, huge, negative, NaN, empty.
const POOL: &[&str] = &[
    "-1",
    "0",
    "1",
    "3",
    "9223372036854775807",
    "-9223372036854775808",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "0.5",
    "-0.0",
    "\"\"",
    "\"x\"",
    "\"-PXP\"",
    "\"-\"",
    "\"PLGZ\"",
    "true",
    "[]",
    "[\"\"]",
    "[\"-PLP\", \"-PL\"]",
    "[\"-PLP\", \"GGGG\"]",
    "[-1, 5]",
    "{}",
    "{ model = \"bernoulli\", loss = nan }",
    "\"plexe\"",
    "\"perfect\"",
    "\"ring\"",
    "\"campaign\"",
];

/// Every key path of a table (tables included), in a deterministic order.
fn paths(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let p = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        out.push(p.clone());
        if let toml::Value::Table(inner) = v {
            paths(inner, &p, out);
        }
    }
}

fn table_at<'a>(t: &'a mut toml::Table, path: &[&str]) -> Option<&'a mut toml::Table> {
    let mut cur = t;
    for p in path {
        cur = cur.get_mut(*p)?.as_table_mut()?;
    }
    Some(cur)
}

fn pick<'a, T>(rng: &mut SimRng, items: &'a [T]) -> &'a T {
    &items[rng.random_range(0..items.len())]
}

/// One random mutation of a valid file's text.
fn mutate(rng: &mut SimRng, text: &str) -> String {
    let mut table: toml::Table = toml::from_str(text).expect("valid base file");
    let edits = rng.random_range(1..=3);
    for _ in 0..edits {
        let mut all = Vec::new();
        paths(&table, "", &mut all);
        let op = rng.random_range(0..8);
        let path = pick(rng, &all).clone();
        let parts: Vec<&str> = path.split('.').collect();
        let (parent, last) = parts.split_at(parts.len() - 1);
        let Some(t) = table_at(&mut table, parent) else {
            continue;
        };
        match op {
            // delete a key (or a whole table)
            0 => {
                t.remove(last[0]);
            }
            // replace a value with one from the pool
            1 | 2 => {
                let v: toml::Value =
                    toml::from_str::<toml::Table>(&format!("v = {}", pick(rng, POOL)))
                        .expect("pool values are TOML")["v"]
                        .clone();
                t.insert(last[0].to_owned(), v);
            }
            // rename a key with a typo (an unknown key)
            3 => {
                if let Some(v) = t.remove(last[0]) {
                    let mut k: Vec<char> = last[0].chars().collect();
                    let i = rng.random_range(0..k.len());
                    k[i] = pick(rng, &['x', '_', 'e', 's']).to_owned();
                    t.insert(k.into_iter().collect(), v);
                }
            }
            // plant configurations: unknown letters, empty, mixed lengths
            4 => {
                let v: toml::Value = toml::from_str::<toml::Table>(&format!(
                    "v = {}",
                    pick(
                        rng,
                        &[
                            "[]",
                            "[\"\"]",
                            "[\"-PQP\"]",
                            "[\"-PLP\", \"-PL\"]",
                            "[\"P-LP\"]",
                            "[\"-\"]"
                        ]
                    )
                ))
                .unwrap()["v"]
                    .clone();
                let key = if table.contains_key("grid") {
                    "grid"
                } else {
                    ""
                };
                let target = if key.is_empty() {
                    Some(&mut table)
                } else {
                    table.get_mut("grid").and_then(|g| g.as_table_mut())
                };
                if let Some(target) = target {
                    target.remove("n");
                    target.remove("alphabet");
                    target.remove("alphabets");
                    target.insert("configs".into(), v);
                }
            }
            // an extreme value of the same type: NaN, ±∞, huge, negative, empty
            6 | 7 => {
                let v = match t.get(last[0]) {
                    Some(toml::Value::Float(_)) => toml::Value::Float(*pick(
                        rng,
                        &[
                            f64::NAN,
                            f64::INFINITY,
                            f64::NEG_INFINITY,
                            -1.0,
                            0.0,
                            1e308,
                            1e-300,
                        ],
                    )),
                    Some(toml::Value::Integer(_)) => toml::Value::Integer(*pick(
                        rng,
                        &[i64::MIN, -1, 0, 1, 11, 65, 4_294_967_296, i64::MAX],
                    )),
                    Some(toml::Value::String(_)) => {
                        toml::Value::String((*pick(rng, &["", " ", "-", "PLGX", "ring"])).into())
                    }
                    Some(toml::Value::Array(_)) => toml::Value::Array(Vec::new()),
                    Some(toml::Value::Boolean(b)) => toml::Value::Boolean(!b),
                    _ => continue,
                };
                t.insert(last[0].to_owned(), v);
            }
            // set an integer field to a huge or negative value
            _ => {
                let huge = pick(rng, &["-7", "0", "4294967296", "100000000000", "1e20"]);
                let v: toml::Value =
                    toml::from_str::<toml::Table>(&format!("v = {huge}")).unwrap()["v"].clone();
                t.insert(last[0].to_owned(), v);
            }
        }
    }
    let mut out = toml::to_string(&table).unwrap_or_default();
    // now and then, break the syntax
    if rng.random_range(0..10) == 0 && !out.is_empty() {
        let cut = rng.random_range(0..out.len());
        if !out.is_char_boundary(cut) {
            return out;
        }
        out.truncate(cut);
        out.push_str(pick::<&str>(
            rng,
            &["[", "= =", "\"", "]]", "a.b.c = 1\na = 2"],
        ));
    }
    out
}

/// A valid file exercising the channel, controller and comm tables.
const RICH: &str = r#"
kind = "braking"
configs = ["-PLP", "-GGL", "-AGP"]
cruise_speed_kmh = 90.0
election = false
[scenario]
deceleration = 6.0
max_duration_s = 20.0
[comm]
interval_steps = 10
offsets = [1, 2, 3, 4]
[controllers.ploeg]
headway_s = 0.6
[controllers.gsbl]
k = 0.7
[channel.loss]
model = "gilbert_elliott"
p_good_to_bad = 0.1
[channel.delay]
model = "uniform_jitter"
min_s = 0.0
max_s = 0.02
[powertrain]
lag_s = 0.4
[output]
csv = true
svg = false
"#;

#[test]
fn fuzz_two_thousand_mutations_never_panic() {
    let mut bases: Vec<(String, String)> = [
        "smoke.toml",
        "braking_4cars.toml",
        "sinusoidal_4cars.toml",
        "smoke_sweep.toml",
    ]
    .iter()
    .map(|n| (n.to_string(), fs::read_to_string(scenario(n)).unwrap()))
    .collect();
    bases.push(("rich.toml".into(), RICH.to_owned()));
    bases.push((
        "ring_smoke.toml".into(),
        fs::read_to_string(scenario("ring_smoke.toml")).unwrap(),
    ));
    bases.push((
        "ring_rich.toml".into(),
        crate::cli_ring::RING_RICH.to_owned(),
    ));
    bases.push(("ring_one.toml".into(), crate::cli_ring::RING_ONE.to_owned()));
    for n in NAMED_FILES {
        bases.push((n.to_string(), fs::read_to_string(scenario(n)).unwrap()));
    }
    for (name, text) in &bases {
        parse_str(text, name).unwrap_or_else(|e| panic!("base {name}: {e}"));
    }
    // fixed in CI; `MIXPLAT_FUZZ_SEED=k` explores other mutation sequences locally
    let seed = std::env::var("MIXPLAT_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(6);
    let mut rng = RngStreams::new(seed).stream("cli-fuzz");
    let (mut accepted, mut rejected, mut runs, mut ring_runs) = (0, 0, 0, 0);
    let mut kinds = std::collections::BTreeMap::<String, usize>::new();
    for case in 0..2000 {
        let (name, base) = pick(&mut rng, &bases);
        let text = mutate(&mut rng, base);
        let parsed = parse_str(&text, "fuzz.toml");
        if let Ok(file) = &parsed {
            // the resolved file loads back to the same file
            assert_resolved_round_trip(file, &format!("case {case} ({name})"));
        }
        match parsed {
            Ok(ScenarioFile::Experiment(exp)) => {
                accepted += 1;
                exp.setup.validate().expect("an accepted set-up validates");
                assert!(!exp.configs.is_empty());
                assert!(exp.configs.iter().all(|c| c.len() == exp.configs[0].len()));
                // a handful of tiny runs: accepted set-ups must simulate
                if runs < 4 && exp.configs[0].len() <= 4 {
                    runs += 1;
                    let mut setup = exp.setup.clone();
                    if let mixplat::Scenario::Sinusoidal(p) = &mut setup.scenario {
                        p.duration_s = p.duration_s.min(2.0);
                    }
                    let sim = mixplat::PlatoonSimulation::new(&setup, &exp.configs[0])
                        .unwrap_or_else(|e| panic!("case {case} ({name}): {e}\n{text}"));
                    let _ = sim.run();
                }
            }
            Ok(ScenarioFile::Ring(ring)) => {
                accepted += 1;
                assert!(!ring.campaign.jobs.is_empty());
                for job in &ring.campaign.jobs {
                    let setup = job.setup(&ring.campaign.base);
                    setup.validate().expect("an accepted ring set-up validates");
                    assert!(setup.vehicle_count() <= mixplat::config_file::MAX_RING_VEHICLES);
                    // a few tiny ring runs: accepted set-ups must simulate
                    let work = setup.vehicle_count() as f64 * (setup.warmup_s + setup.measure_s)
                        / setup.dt_s;
                    if ring_runs < 4 && work <= 1e4 {
                        ring_runs += 1;
                        let sim = mixplat::ring::RingSimulation::new(&setup)
                            .unwrap_or_else(|e| panic!("case {case} ({name}): {e}\n{text}"));
                        let _ = sim.run();
                    }
                }
            }
            Ok(_) => accepted += 1,
            Err(e) => {
                rejected += 1;
                let kind = format!("{e:?}");
                let kind = kind.split([' ', '{', '(']).next().unwrap_or("").to_owned();
                *kinds.entry(kind).or_insert(0) += 1;
                let msg = e.to_string();
                assert!(
                    msg.starts_with("fuzz.toml") && msg.len() > 12,
                    "case {case} ({name}): unhelpful error `{msg}`\n{text}"
                );
            }
        }
    }
    println!(
        "fuzz: {accepted} accepted ({runs} platoon and {ring_runs} ring runs), {rejected} \
         rejected: {kinds:?}"
    );
    assert!(
        accepted > 50 && rejected > 500,
        "{accepted} accepted, {rejected} rejected"
    );
}

#[test]
fn help_is_complete_for_every_subcommand() {
    let text = mixplat_ok(&["--help"]);
    for sub in ["run", "sweep", "merge", "topology", "validate"] {
        assert!(text.contains(sub), "--help lists `{sub}`:\n{text}");
        let help = mixplat_ok(&[sub, "--help"]);
        assert!(help.contains("Usage: mixplat"), "{help}");
    }
    let help = mixplat_ok(&["sweep", "--help"]);
    for flag in ["--threads", "--shard", "--fresh", "--out"] {
        assert!(help.contains(flag), "sweep --help lists {flag}");
    }
}

#[test]
fn topology_prints_c_and_c_prime() {
    let text = mixplat_ok(&["topology", "-GGPP"]);
    // docs/model.md, *Configurations, egoLeader and topology* test vector of `-GGPP`
    assert!(
        text.contains("rows: 10000 / 11100 / 11110 / 00110 / 00111"),
        "{text}"
    );
    let text = mixplat_ok(&["topology", "GGGGG"]);
    assert!(
        text.contains("rows: 111000 / 111100 / 101110 / 100111 / 100011"),
        "{text}"
    );
    assert!(mixplat_fails(&["topology", "-PXP"]).contains("position 2"));
}

#[test]
fn validate_and_run_report_errors_without_writing() {
    let dir = TempDir::new("cli", "bad");
    fs::create_dir_all(dir.path()).unwrap();
    let bad = dir.path().join("bad.toml");
    fs::write(
        &bad,
        "kind = \"braking\"\n[controllers.ploeg]\nheadway = 0.5\n",
    )
    .unwrap();
    let bad = bad.to_str().unwrap();
    let out = mixplat(&["validate", bad]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("did you mean `headway_s`?"));
    let target = dir.path().join("out");
    let target_dir = target.to_str().unwrap();
    assert!(mixplat_fails(&["run", bad, "--out", target_dir]).contains("bad.toml:3:1"));
    assert!(!target.exists(), "nothing written for a rejected file");
    let campaign = "scenarios/worst_cases.toml";
    assert!(mixplat_fails(&["run", campaign, "--out", target_dir]).contains("mixplat sweep"));
    assert!(!target.exists());
    mixplat_ok(&[
        "validate",
        "scenarios/smoke.toml",
        "scenarios/smoke_sweep.toml",
    ]);
}

/// `mixplat validate FILE --resolved > r.toml && mixplat validate r.toml` for every
/// shipped file: r.toml is pure TOML, loads to what FILE loads to and resolves to itself.
#[test]
fn validate_resolved_prints_every_shipped_file_loadably() {
    let files: Vec<PathBuf> = shipped_scenarios().iter().map(|n| scenario(n)).collect();
    assert_validate_prints_resolved(&files);
}

#[test]
fn sweep_command_writes_worst_cases_and_guards_its_folder() {
    let dir = TempDir::new("cli", "cli-sweep");
    let out = dir.path().to_str().unwrap();
    let file = "scenarios/smoke_sweep.toml";
    mixplat_ok(&["sweep", file, "--out", out, "--threads", "2"]);
    for f in [
        "configs.csv",
        "vehicles.csv",
        "worst_cases.csv",
        "sweep.json",
        // as the worst_cases example draws them: one per (scenario, N)
        "distribution_braking_n3.svg",
    ] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    // the same campaign resumes (the rerun policy, tested at every entry point in
    // `rerun.rs`)
    let resumed = mixplat_ok(&["sweep", file, "--out", out]);
    assert!(resumed.contains("(0 computed, 4 reused)"), "{resumed}");
    let merged = dir.path().join("merged");
    mixplat_ok(&["merge", out, "--out", merged.to_str().unwrap()]);
    assert_eq!(
        fs::read(dir.path().join("configs.csv")).unwrap(),
        fs::read(merged.join("configs.csv")).unwrap()
    );
}

/// The largest |V0 speed − profile| [m/s] more than `lag_s` after the manoeuvre start and
/// after every corner of the profile, and the run's end time.
fn profile_tracking(setup: &PlatoonSetup, config: &str, lag_s: f64) -> (f64, f64) {
    let profile = setup.leader_profile.clone().expect("a profile");
    let mut setup = setup.clone();
    setup.record_trace = true;
    let run = mixplat::PlatoonSimulation::new(&setup, &config.parse().unwrap())
        .unwrap()
        .run();
    assert!(run.summary.collision.is_none(), "{config} collided");
    let trace = run.trace.expect("a trace");
    let corners: Vec<f64> = profile.points().iter().map(|p| p.0).collect();
    let mut worst: f64 = 0.0;
    for (k, &t) in trace.time_s.iter().enumerate() {
        let m = t - setup.start_s;
        if m < lag_s || corners.iter().any(|&c| (m - c) >= 0.0 && (m - c) < lag_s) {
            continue;
        }
        worst = worst.max((trace.states[k][0].speed - profile.speed_at(m)).abs());
    }
    (worst, *trace.time_s.last().unwrap())
}

#[test]
fn a_leader_profile_loads_runs_and_v0_follows_it() {
    let mut exp = experiment("leader_profile.toml");
    let profile = exp.setup.leader_profile.clone().expect("the CSV was read");
    assert_eq!(profile.points().len(), 9);
    assert!((profile.speed_at(8.0) - 20.0 / 3.6).abs() < 1e-12);
    assert!((profile.speed_at(41.0) - 5.0 / 3.6).abs() < 1e-12);
    exp.configs.truncate(2);
    let dir = TempDir::new("cli", "leader-profile");
    let out = run_experiment(&exp, dir.path(), false).unwrap();
    assert_eq!(out.result.configs.len(), 2);
    assert!(dir.path().join("configs.csv").exists());
    let (worst, end) = profile_tracking(&exp.setup, "-PLG", 3.0);
    assert!(worst < 0.5, "V0 tracking error {worst} m/s");
    let mixplat::Scenario::Sinusoidal(p) = exp.setup.scenario else {
        panic!("sinusoidal")
    };
    assert!(
        (end - (exp.setup.start_s + p.duration_s)).abs() < 1e-6,
        "{end}"
    );

    // braking: the profile brings V0 to a stop, the stop rule ends the run
    fs::write(
        dir.path().join("stop.csv"),
        "time_s,speed_mps\n0,20\n10,10\n12,10\n20,0\n",
    )
    .unwrap();
    let toml_path = dir.path().join("stop.toml");
    fs::write(
        &toml_path,
        "kind = \"braking\"\nconfigs = [\"-PLG\"]\ncruise_speed_kmh = 72\n\
         [scenario]\nleader_profile = \"stop.csv\"\nmax_duration_s = 60\n",
    )
    .unwrap();
    let Ok(ScenarioFile::Experiment(stop)) = load_file(&toml_path) else {
        panic!("stop.toml loads")
    };
    let (worst, end) = profile_tracking(&stop.setup, "-PLG", 3.0);
    assert!(worst < 0.5, "V0 tracking error {worst} m/s");
    assert!(
        end > stop.setup.start_s + 19.0 && end < stop.setup.start_s + 40.0,
        "{end}"
    );
}

#[test]
fn leader_profile_errors_name_the_key_and_the_csv_position() {
    let dir = TempDir::new("cli", "leader-profile-errors");
    fs::create_dir_all(dir.path()).unwrap();
    let toml_path = dir.path().join("exp.toml");
    let toml_name = toml_path.display().to_string();
    let load = |csv: &str| {
        fs::write(
            &toml_path,
            format!("kind = \"braking\"\n[scenario]\nleader_profile = \"{csv}\"\n"),
        )
        .unwrap();
        load_file(&toml_path).unwrap_err().to_string()
    };
    let missing = dir.path().join("missing.csv").display().to_string();
    let e = load("missing.csv");
    assert!(
        e.starts_with(&format!(
            "{toml_name}:3:18: `scenario.leader_profile`: cannot read `{missing}`: "
        )),
        "{e}"
    );
    fs::write(
        dir.path().join("bad.csv"),
        "time_s,speed_kmh\n0,100\n10,fast\n",
    )
    .unwrap();
    let bad = dir.path().join("bad.csv").display().to_string();
    assert_eq!(
        load("bad.csv"),
        format!(
            "{toml_name}:3:18: `scenario.leader_profile`: {bad}:3:4: `speed_kmh`: `fast` is \
             not a number"
        )
    );
    // not a path, and not at the top level
    assert!(err("kind = \"braking\"\n[scenario]\nleader_profile = 3\n")
        .starts_with("t.toml:3:18: `scenario.leader_profile`: expected the path of a CSV"));
    assert_eq!(
        err("kind = \"braking\"\nleader_profile = \"p.csv\"\n"),
        "t.toml:2:18: unknown key `leader_profile` (did you mean `scenario.leader_profile`?)"
    );
}

/// The shipped files of the library's experiments (`kind = "ego_leader"`, `"beacon_loss"`,
/// `"string_stability"`, `"exhaustive"`).
const NAMED_FILES: [&str; 4] = [
    "ego_leader.toml",
    "beacon_loss.toml",
    "string_stability.toml",
    "exhaustive16.toml",
];

fn named(text: &str, name: &str) -> NamedExperiment {
    match parse_str(text, name) {
        Ok(ScenarioFile::Named(e)) => e,
        other => panic!("{name}: expected a library experiment, got {other:?}"),
    }
}

/// Asserts that two folders hold the same files, byte for byte.
#[track_caller]
fn assert_same_files(a: &Path, b: &Path, names: &[&str]) {
    for name in names {
        let x = fs::read(a.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let y = fs::read(b.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(x == y, "{name} differs");
    }
}

#[test]
fn named_files_hold_the_examples_defaults() {
    let ego = named(
        &fs::read_to_string(scenario("ego_leader.toml")).unwrap(),
        "ego_leader.toml",
    );
    // the example's flags: --seed 1 --config -PLPP
    let example = EgoLeaderParams {
        seed: 1,
        config: "-PLPP".into(),
    };
    assert_eq!(ego.params, ExperimentParams::EgoLeader(example.clone()));
    assert_eq!(example, EgoLeaderParams::default());
    let bl = named(
        &fs::read_to_string(scenario("beacon_loss.toml")).unwrap(),
        "beacon_loss.toml",
    );
    // the example's flags: --n 8 --seeds 10
    let example = BeaconLossParams { n: 8, seeds: 10 };
    assert_eq!(bl.params, ExperimentParams::BeaconLoss(example));
    assert_eq!(example, BeaconLossParams::default());
    // an empty file is the defaults too
    assert_eq!(
        named("kind = \"beacon_loss\"\n", "b.toml").params,
        bl.params
    );
    assert_eq!(
        named("kind = \"ego_leader\"\n", "e.toml").params,
        ego.params
    );
    // the analysis examples' flags are their params' defaults, and so the shipped files
    for (file, params) in [
        (
            "string_stability.toml",
            ExperimentParams::StringStability(StringStabilityParams::default()),
        ),
        (
            "exhaustive16.toml",
            ExperimentParams::Exhaustive(ExhaustiveParams::default()),
        ),
    ] {
        let shipped = named(&fs::read_to_string(scenario(file)).unwrap(), file);
        assert_eq!(shipped.params, params, "{file}");
    }
    assert_eq!(
        named("kind = \"exhaustive\"\n", "x.toml").params,
        ExperimentParams::Exhaustive(ExhaustiveParams::default())
    );
}

/// `mixplat run` on small analysis files writes what the library calls of the examples
/// write, byte for byte (the exhaustive checkpoint aside: it records the screen's wall
/// time), and prints the same report.
#[test]
fn analysis_tomls_match_the_library_calls_byte_for_byte() {
    let dir = TempDir::new("cli", "analysis-run");
    fs::create_dir_all(dir.path()).unwrap();
    let ss_text = "kind = \"string_stability\"\nconfigs = [\"-AAAA\", \"-PLG\"]\n\
                   points = 40\nduration_s = 30.0\n";
    let ss_file = dir.path().join("ss.toml");
    fs::write(&ss_file, ss_text).unwrap();
    let mine = dir.path().join("ss_run");
    let stdout = mixplat_ok(&[
        "run",
        ss_file.to_str().unwrap(),
        "--out",
        mine.to_str().unwrap(),
    ]);
    let theirs = dir.path().join("ss_lib");
    let params = StringStabilityParams {
        configs: vec!["-AAAA".into(), "-PLG".into()],
        points: 40,
        duration_s: 30.0,
        ..StringStabilityParams::default()
    };
    let outcome = stability_report::run(&params, &theirs).expect("runs");
    let figures: Vec<String> = outcome
        .configs
        .iter()
        .map(|c| c.figure.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(figures.len(), 2);
    let figures: Vec<&str> = figures.iter().map(String::as_str).collect();
    assert_same_files(&mine, &theirs, &figures);
    let (m, t) = (mine.display().to_string(), theirs.display().to_string());
    assert_eq!(stdout, outcome.text.replace(&t, &m));
    let e = mixplat_fails(&["run", ss_file.to_str().unwrap(), "--seed", "3"]);
    assert!(e.contains("has no seed"), "{e}");

    let ex_text = "kind = \"exhaustive\"\nn = 5\nchunk = 20\ntop = 5\nsample = 4\n\
                   refine = 1\nrefine_starts = 1\nseed = 9\n";
    let ex_file = dir.path().join("ex.toml");
    fs::write(&ex_file, ex_text).unwrap();
    let mine = dir.path().join("ex_run");
    mixplat_ok(&[
        "run",
        ex_file.to_str().unwrap(),
        "--seed",
        "4",
        "--out",
        mine.to_str().unwrap(),
    ]);
    let theirs = dir.path().join("ex_lib");
    let params = ExhaustiveParams {
        n: 5,
        chunk: 20,
        top: 5,
        sample: 4,
        refine: 1,
        refine_starts: 1,
        seed: 4, // --seed overrides the file's 9
        ..ExhaustiveParams::default()
    };
    let outcome = exhaustive::run(&params, &theirs).expect("runs");
    assert_eq!(outcome.total, 81);
    assert_eq!(outcome.screened, 81);
    let csvs = [
        "top_sinusoidal.csv",
        "top_braking.csv",
        "sample_sinusoidal.csv",
        "sample_braking.csv",
    ];
    assert_same_files(&mine, &theirs, &csvs);
}

#[test]
fn ego_leader_toml_reproduces_the_example_gaps_byte_for_byte() {
    let mine = TempDir::new("cli", "ego-run");
    let theirs = TempDir::new("cli", "ego-example");
    // `mixplat run`, end to end (with --seed overriding the file's seed to the same 1)
    let stdout = mixplat_ok(&[
        "run",
        "scenarios/ego_leader.toml",
        "--seed",
        "1",
        "--out",
        mine.path().to_str().unwrap(),
    ]);
    // what `cargo run --example ego_leader -- --out DIR` does
    let example = EgoLeaderParams {
        seed: 1,
        config: "-PLPP".into(),
    };
    let outcome = run_ego_leader(&example, theirs.path()).expect("runs");
    outcome
        .check()
        .expect("the election reduces V3's oscillation");
    assert_eq!(file_names(&outcome.written), ["gaps.csv", "gaps.svg"]);
    assert_same_files(mine.path(), theirs.path(), &["gaps.csv", "gaps.svg"]);
    let csv = fs::read_to_string(mine.path().join("gaps.csv")).unwrap();
    assert!(csv.starts_with(
        "time_s,gap_v3_election,gap_v4_election,gap_v3_no_election,gap_v4_no_election\n"
    ));
    // the printed report but for the folder
    let theirs_dir = theirs.path().display().to_string();
    let mine_dir = mine.path().display().to_string();
    assert_eq!(stdout, outcome.report.replace(&theirs_dir, &mine_dir));
    assert!(
        stdout.contains("peak-to-peak gap oscillation over [5, 65] s"),
        "{stdout}"
    );
}

#[test]
fn beacon_loss_toml_matches_the_library_call_byte_for_byte() {
    let mine = TempDir::new("cli", "bl-run");
    let theirs = TempDir::new("cli", "bl-example");
    let text = "kind = \"beacon_loss\"\nname = \"bl_small\"\nn = 4\nseeds = 1\n";
    let file = mine.path().join("bl_small.toml");
    fs::create_dir_all(mine.path()).unwrap();
    fs::write(&file, text).unwrap();
    let out = mine.path().join("out");
    let stdout = mixplat_ok(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    // what `cargo run --example beacon_loss -- --n 4 --seeds 1 --out DIR` does
    let mut progress = Vec::new();
    let outcome = run_beacon_loss(
        &BeaconLossParams { n: 4, seeds: 1 },
        theirs.path(),
        &mut |line| progress.push(line.to_owned()),
    )
    .expect("runs");
    let names = ["runs.csv", "summary.csv", "figure_beacon_loss.svg"];
    assert_eq!(file_names(&outcome.written), names);
    assert_same_files(&out, theirs.path(), &names);
    assert_eq!(outcome.picks.len(), 6);
    assert_eq!(outcome.runs, 6 * 2 * 9);
    let runs = fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1 + 6 * 2 * 9);
    // progress lines (timings aside), then the files and the summary
    assert_eq!(progress.len(), 5);
    for line in progress.iter().filter(|l| l.starts_with("picked ")) {
        assert!(stdout.contains(line.as_str()), "{line}\n{stdout}");
    }
    assert!(stdout.contains(&format!("wrote {}", out.join("runs.csv").display())));
    assert!(stdout.contains(&outcome.summary), "{stdout}");
    // --seed has no meaning for a file running seeds 1..=seeds
    let e = mixplat_fails(&["run", file.to_str().unwrap(), "--seed", "2"]);
    assert!(e.contains("set `seeds` in the file"), "{e}");
    let e = mixplat_fails(&["sweep", file.to_str().unwrap()]);
    assert!(e.contains("run it with `mixplat run"), "{e}");
}

#[test]
fn named_files_round_trip_resolved() {
    for name in NAMED_FILES {
        let file = load_file(&scenario(name)).unwrap();
        let text = assert_resolved_round_trip(&file, name);
        assert!(text.contains(&format!("name = \"{}\"", name.trim_end_matches(".toml"))));
    }
    for text in [
        "kind = \"ego_leader\"\nname = \"x\"\nseed = 7\nconfig = \"-PLPPGL\"\n",
        "kind = \"beacon_loss\"\nn = 3\nseeds = 1000\n",
        "kind = \"string_stability\"\nconfigs = [\"-GGP\"]\npoints = 2\namplitude_kmh = 0.5\n",
        "kind = \"exhaustive\"\nn = 3\nalphabet = \"PPA\"\nlimit = 5\nthreads = 1\n\
         comm = \"perfect\"\nfresh = true\nno_sim = true\n",
    ] {
        assert_resolved_round_trip(&parse_str(text, "r.toml").unwrap(), "r.toml");
    }
    let files: Vec<PathBuf> = NAMED_FILES.iter().map(|n| scenario(n)).collect();
    assert_validate_prints_resolved(&files);
}

#[test]
fn named_file_errors_name_the_key_position_and_range() {
    let bl = "kind = \"beacon_loss\"\n";
    let ego = "kind = \"ego_leader\"\n";
    assert_rejected(
        &format!("{bl}n = 2\n"),
        "t.toml:2:5: invalid `n` = 2: expected 3..=12",
        &[],
    );
    assert_rejected(
        &format!("{bl}n = 13\n"),
        "t.toml:2:5: invalid `n` = 13: expected 3..=12",
        &[],
    );
    assert_rejected(
        &format!("{bl}seeds = 0\n"),
        "t.toml:2:9: invalid `seeds` = 0: expected 1..=1000",
        &[],
    );
    assert_rejected(
        &format!("{bl}n = -1\n"),
        "t.toml:2:5: `n`",
        &["invalid value"],
    );
    assert_rejected(
        &format!("{bl}seeds = 1.5\n"),
        "t.toml:2:9: `seeds`",
        &["float"],
    );
    assert_rejected(
        &format!("{bl}seed = 3\n"),
        "t.toml:2:1: unknown key `seed` (did you mean `seeds`?)",
        &[],
    );
    assert_rejected(
        &format!("{bl}[output]\ncsv = true\n"),
        "t.toml:2:",
        &["unknown key `output`"],
    );
    assert_rejected(
        &format!("{ego}config = \"-PLP\"\n"),
        "t.toml:2:10: invalid `config` = \"-PLP\": expected 5..=64 vehicles",
        &[],
    );
    assert_rejected(
        &format!("{ego}config = \"-PQPP\"\n"),
        "t.toml:2:10: invalid `config` = \"-PQPP\": expected a configuration",
        &[],
    );
    assert_rejected(
        &format!("{ego}config = \"PLPPP\"\n"),
        "t.toml:2:10: invalid `config`",
        &["independent head"],
    );
    assert_rejected(
        &format!("{ego}configs = \"-PLPP\"\n"),
        "t.toml:2:1: unknown key `configs` (did you mean `config`?)",
        &[],
    );
    assert_rejected(
        &format!("{ego}sede = 1\n"),
        "t.toml:2:1: unknown key `sede` (did you mean `seed`?)",
        &[],
    );
    assert_rejected(
        &format!("{ego}name = \"../x\"\n"),
        "t.toml:2:8: `name`",
        &["not a usable folder name"],
    );
    assert_rejected(
        "kind = \"beacon_los\"\n",
        "t.toml:1:8: `kind`",
        &["did you mean `beacon_loss`?"],
    );
    let ss = "kind = \"string_stability\"\n";
    let ex = "kind = \"exhaustive\"\n";
    assert_rejected(
        &format!("{ss}configs = [\"-PQ\"]\n"),
        "t.toml:2:11: invalid `configs` = -PQ: expected a configuration",
        &[],
    );
    assert_rejected(
        &format!("{ss}points = 1\n"),
        "t.toml:2:10: invalid `points` = 1: expected at least 2 grid points",
        &[],
    );
    assert_rejected(
        &format!("{ss}duration_s = nan\n"),
        "t.toml:2:14: invalid `duration_s` = NaN",
        &[],
    );
    assert_rejected(
        &format!("{ss}amplitude = 2.0\n"),
        "t.toml:2:1: unknown key `amplitude` (did you mean `amplitude_kmh`?)",
        &[],
    );
    assert_rejected(
        &format!("{ex}alphabet = \"PQ\"\n"),
        "t.toml:2:12: invalid `alphabet` = PQ: expected follower letters",
        &[],
    );
    assert_rejected(
        &format!("{ex}chunk = 0\n"),
        "t.toml:2:9: invalid `chunk` = 0",
        &[],
    );
    assert_rejected(
        &format!("{ex}n = 99\n"),
        "t.toml:2:5: invalid `n` = 99",
        &[],
    );
    assert_rejected(
        &format!("{ex}no_sims = true\n"),
        "t.toml:2:1: unknown key `no_sims` (did you mean `no_sim`?)",
        &[],
    );
    assert_rejected(
        &format!("{ex}comm = \"radio\"\n"),
        "t.toml:2:8: `comm`",
        &["unknown variant"],
    );
    assert!(matches!(
        parse_str(&format!("{bl}n = 99\n"), "t.toml"),
        Err(ConfigFileError::Param { ref key, .. }) if key == "n"
    ));
    // values that used to validate and then panic, abort or fail half-way at run time
    assert_rejected(
        &format!("{ex}top = 9223372036854775807\n"),
        "t.toml:2:7: invalid `top` = 9223372036854775807: expected 1..=100000",
        &[],
    );
    assert_rejected(
        &format!("{ex}sample = 100001\n"),
        "t.toml:2:10: invalid `sample` = 100001: expected 1..=100000",
        &[],
    );
    assert_rejected(
        &format!("{ex}n = 2000\nalphabet = \"P\"\n"),
        "t.toml:2:5: invalid `n` = 2000: expected 2..=64 vehicles",
        &[],
    );
    assert_rejected(
        &format!("{ss}points = 100000000000\n"),
        "t.toml:2:10: invalid `points` = 100000000000: expected 2..=100000",
        &[],
    );
    assert_rejected(
        &format!("{ss}duration_s = 20.0\n"),
        "t.toml:2:14: invalid `duration_s` = 20: expected at least the measured window",
        &[],
    );
    for (configs, expected) in [
        ("[\"-\"]", "invalid `configs` = -: expected 2..=64 vehicles"),
        (
            "[\"PAA\"]",
            "invalid `configs` = PAA: expected an independent head",
        ),
        (
            "[\"-AA\", \"-AA\"]",
            "invalid `configs` = -AA: expected distinct",
        ),
    ] {
        assert_rejected(
            &format!("{ss}configs = {configs}\n"),
            &format!("t.toml:2:11: {expected}"),
            &[],
        );
    }
}

/// `mixplat validate`'s paragraph of a beacon-loss file counts the runs the experiment
/// makes.
#[test]
fn beacon_loss_description_counts_the_sweep_runs() {
    let file = parse_str("kind = \"beacon_loss\"\nseeds = 3\n", "t.toml").unwrap();
    let per_seed = mixplat::experiments::beacon_loss::runs_per_seed();
    assert_eq!(per_seed, 6 * 2 * 9);
    assert!(
        file.describe()
            .contains("6 configurations × 2 scenarios × 9 channels × 3 seeds = 324 runs"),
        "{}",
        file.describe()
    );
}

/// `validate` stops what would not finish, gives the size and the time of a screen,
/// warns about what is probably a mistake and reports every problem of a file at once.
#[test]
fn validate_gives_sizes_warnings_and_every_problem() {
    let dir = TempDir::new("cli", "validate-more");
    fs::create_dir_all(dir.path()).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_owned()
    };
    let huge = write("huge.toml", "kind = \"exhaustive\"\nn = 40\n");
    let sixteen = write("sixteen.toml", "kind = \"exhaustive\"\nn = 16\n");
    let repeated = write(
        "repeated.toml",
        "kind = \"campaign\"\n[grid]\nscenarios = [\"braking\"]\nn = [3]\nalphabets = [\"PL\"]\nseeds = [1, 1]\n",
    );
    let bad = write(
        "bad.toml",
        "kind = \"braking\"\nconfigs = [\"-PL\"]\ndt_s = 0.5\nseed = \"one\"\n",
    );
    let out = mixplat(&["validate", &huge, &sixteen, &repeated, &bad]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success());
    // 3^39 configurations: refused, with what it would cost
    assert!(
        stdout.contains("huge.toml: invalid `limit` = none"),
        "{stdout}"
    );
    assert!(stdout.contains("years of screening"), "{stdout}");
    // 3^15 = 14 348 907 configurations at 2 million a second
    assert!(
        stdout.contains("all 14348907 configurations (about 7 s"),
        "{stdout}"
    );
    assert!(
        stdout.contains("warning: `grid.seeds` repeats 1"),
        "{stdout}"
    );
    // both problems of bad.toml, each at its line, in plain words
    assert!(stdout.contains("bad.toml:4:8: `seed`"), "{stdout}");
    assert!(stdout.contains("a whole number ≥ 0"), "{stdout}");
    assert!(
        stdout.contains("bad.toml:3:8: invalid `dt_s` = 0.5"),
        "{stdout}"
    );
    assert!(!stdout.contains("u64"), "{stdout}");
}

/// An example that fails says so in one ordinary line, without a backtrace even when
/// one is asked for (cargo builds the examples next to the test binaries).
#[test]
fn an_example_error_is_one_line_without_a_backtrace() {
    let deps = std::env::current_exe().unwrap();
    let example = deps
        .parent()
        .and_then(Path::parent)
        .unwrap()
        .join("examples")
        .join(format!("braking_4cars{}", std::env::consts::EXE_SUFFIX));
    assert!(example.exists(), "{}", example.display());
    let dir = TempDir::new("cli", "example-error");
    let out = std::process::Command::new(example)
        .args(["--configs", "-PX", "--out", dir.path().to_str().unwrap()])
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("error: ") && stderr.contains("-PX"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("backtrace") && !stderr.contains("Caused by"),
        "{stderr}"
    );
}
