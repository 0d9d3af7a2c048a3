//! Ring files through `mixplat`: the shipped ring scenarios are the ring
//! examples' job lists, the tiny one reproduces the example engine's files byte for byte,
//! errors are clean, and the commands dispatch, guard their folders and merge.

use std::fs;

use clap::Parser;
use mixplat::campaign::ring::{jobs_for_pairs, run_campaign, CampaignFigure, RingCampaign};
use mixplat::cli::ring::{RingCli, RingDefaults};
use mixplat::config_file::{load_file, parse_str, run_ring, RingFigure, RingFile, ScenarioFile};
use mixplat::output::ring::RunRow;
use mixplat::ring::{Composition, Followers, RingSetup, RingSimulation};

use crate::common::{
    assert_rejected, assert_resolved_round_trip, assert_validate_prints_resolved, file_names,
    mixplat_fails, mixplat_ok, quiet, scenario, shipped_scenarios, TempDir,
};

/// A valid ring campaign exercising the pairs, the model tables and the outputs (a fuzz
/// base).
pub const RING_RICH: &str = r#"
kind = "ring_campaign"
length_m = 600.0
lanes = 2
start = "moving"
speed_classes_kmh = [90.0, 110.0]
warmup_s = 2.0
measure_s = 4.0
dt_s = 0.1
chunk_size = 2
[grid]
densities = [15.0, 30.0]
compositions = ["eidm", "G", "mix"]
pairs = [[3, 0.5]]
seeds = [4]
[mobil]
politeness = 0.3
[eidm]
accel = 2.0
[controllers.acc]
headway_s = 1.4
[channel.loss]
model = "bernoulli"
loss = 0.1
[output]
volatility = false
"#;

/// A valid single ring run (a fuzz base).
pub const RING_ONE: &str = r#"
kind = "ring"
length_m = 800.0
density_per_km = 25.0
composition = "L"
n = 5
r = 0.5
seed = 3
warmup_s = 1.0
measure_s = 3.0
dt_s = 0.1
[output]
figure = "throughput"
"#;

fn ring_file(name: &str) -> RingFile {
    match load_file(&scenario(name)) {
        Ok(ScenarioFile::Ring(r)) => r,
        other => panic!("{name}: expected a ring file, got {other:?}"),
    }
}

/// The `ring_campaign` example's defaults.
fn ring_campaign_defaults() -> RingDefaults {
    RingDefaults {
        densities: vec![
            10.0, 20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0,
        ],
        compositions: ["eidm", "acc", "P", "L", "G", "mix"]
            .map(String::from)
            .to_vec(),
        n: vec![4, 8, 16],
        r: vec![0.25, 0.5, 0.75],
        seeds: (1..=10).collect(),
        base: RingSetup::default(),
    }
}

#[test]
fn ring_smoke_reproduces_the_ring_example_engine_byte_for_byte() {
    let mine = TempDir::new("cli-ring", "mine");
    let theirs = TempDir::new("cli-ring", "example");
    let ring = ring_file("ring_smoke.toml");
    // the flags the file's header comment gives, on the ring_campaign example's engine
    let args = RingCli::parse_from([
        "ring_campaign",
        "--length",
        "1000",
        "--warmup",
        "5",
        "--measure",
        "10",
        "--dt",
        "0.1",
        "--densities",
        "20",
        "--compositions",
        "acc,P",
        "--n",
        "4",
        "--r",
        "0.5",
        "--seeds",
        "1,2",
    ])
    .ring;
    let example = args.campaign(&ring_campaign_defaults()).unwrap();
    assert_eq!(ring.campaign, example);
    let outcome = run_ring(&ring, mine.path(), &quiet()).expect("runs");
    let engine = run_campaign(&example, theirs.path(), &quiet()).expect("example engine");
    assert_eq!(outcome.campaign.rows, engine.rows);
    assert_eq!(outcome.campaign.rows.as_ref().map(Vec::len), Some(4));
    for name in ["runs.csv", "volatility.csv", "ring.json"] {
        let a = fs::read(mine.path().join(name)).unwrap();
        let b = fs::read(theirs.path().join(name)).unwrap();
        assert!(a == b, "{name} differs from the example engine's");
    }
    // resumable: a rerun reuses the chunk
    let again = run_ring(&ring, mine.path(), &quiet()).unwrap();
    assert_eq!(again.campaign.chunks_computed, 0);
    assert_eq!(again.campaign.rows, outcome.campaign.rows);
}

#[test]
fn a_single_ring_run_is_its_simulation() {
    let dir = TempDir::new("cli-ring", "one");
    let Ok(ScenarioFile::Ring(ring)) = parse_str(RING_ONE, "ring_one.toml") else {
        panic!("a ring file");
    };
    assert!(ring.is_single());
    let setup = RingSetup {
        length_m: 800.0,
        density_per_km: 25.0,
        composition: Composition::Platoons {
            n: 5,
            r: 0.5,
            followers: Followers::Ploeg,
        },
        seed: 3,
        warmup_s: 1.0,
        measure_s: 3.0,
        dt_s: 0.1,
        ..RingSetup::default()
    };
    assert_eq!(ring.campaign.jobs[0].setup(&ring.campaign.base), setup);
    let outcome = run_ring(&ring, dir.path(), &quiet()).unwrap();
    let o = RingSimulation::new(&setup).unwrap().run();
    let row = RunRow::new(&setup.composition, 25.0, 3, &o);
    assert_eq!(outcome.campaign.rows, Some(vec![row]));
    assert_eq!(
        file_names(&outcome.files),
        ["runs.csv", "volatility.csv", "figure_throughput.svg"]
    );
}

#[test]
fn shipped_ring_campaigns_are_the_examples_job_lists() {
    let example = |defaults: &RingDefaults| {
        RingCli::parse_from(["example"])
            .ring
            .campaign(defaults)
            .unwrap()
    };
    // ring_campaign: the example's defaults
    let full = ring_file("ring_campaign.toml");
    assert_eq!(full.campaign, example(&ring_campaign_defaults()));
    assert_eq!(full.campaign.jobs.len(), 3800);
    // ring_volatility: N = 8, R = 0.5, D = 60, 120, seeds 1..3, dt 0.05
    let vol = ring_file("ring_volatility.toml");
    let defaults = RingDefaults {
        densities: vec![60.0, 120.0],
        n: vec![8],
        r: vec![0.5],
        seeds: vec![1, 2, 3],
        base: RingSetup {
            dt_s: 0.05,
            ..RingSetup::default()
        },
        ..ring_campaign_defaults()
    };
    assert_eq!(
        vol.campaign,
        RingCampaign {
            figure: Some(CampaignFigure::Volatility),
            ..example(&defaults)
        }
    );
    assert_eq!(vol.output.figure, RingFigure::Volatility);
    // the file is the example's campaign, figure included
    let flags = RingCli::parse_from(["example"]).ring;
    assert_eq!(vol.campaign, flags.volatility_campaign().unwrap());
    // ring_throughput: the three panels
    let thr = ring_file("ring_throughput.toml");
    let pairs = [(4, 0.25), (8, 0.5), (16, 0.75)];
    let d = ring_campaign_defaults();
    let jobs = jobs_for_pairs(&d.densities, &d.compositions, &pairs, &[1]).unwrap();
    assert_eq!(thr.campaign.jobs, jobs);
    assert_eq!(
        thr.campaign.base,
        RingSetup {
            dt_s: 0.05,
            ..RingSetup::default()
        }
    );
    assert_eq!(thr.panels, pairs);
    assert_eq!(thr.output.figure, RingFigure::Throughput);
    assert_eq!(
        thr.campaign.figure,
        Some(CampaignFigure::Throughput {
            panels: pairs.to_vec()
        })
    );
    assert_eq!(thr.campaign, flags.throughput_campaign().unwrap());
}

#[test]
fn ring_files_reject_bad_values_cleanly() {
    // (text, the message's start, what else it says)
    let cases: [(&str, &str, &[&str]); 15] = [
        (
            "kind = \"ring\"\ndensity_per_km = nan\n",
            "t.toml:2:18: invalid `density_per_km` = NaN",
            &[],
        ),
        (
            "kind = \"ring\"\ncomposition = \"p\"\n",
            "t.toml:2:15: `composition`",
            &["did you mean `P`?"],
        ),
        (
            "kind = \"ring_campaign\"\n[grid]\ncompositions = [\"acc\", \"mixx\"]\n",
            "t.toml:3:24: `grid.compositions[1]`",
            &["`mix`"],
        ),
        // a platoon longer than the ring
        (
            "kind = \"ring\"\nlength_m = 50\ndensity_per_km = 200\ncomposition = \"P\"\nn = 10\n\
             r = 1.0\n",
            "t.toml:5:5:",
            &["a platoon of 10 vehicles needs"],
        ),
        // a platoon with more vehicles than the ring holds
        (
            "kind = \"ring_campaign\"\nlength_m = 1000\n[grid]\ndensities = [20]\n\
             compositions = [\"G\"]\nn = [64]\nr = [0.5]\n",
            "",
            &["`grid.n`", "longer than the ring's whole traffic"],
        ),
        (
            "kind = \"ring_campaign\"\n[grid]\ndensities = [20, -1]\n",
            "",
            &["invalid `grid.densities` = -1", "(run "],
        ),
        (
            "kind = \"ring\"\nlength_m = 1e300\n",
            "",
            &["at most 100000"],
        ),
        (
            "kind = \"ring_campaign\"\ndensity_per_km = 20\n",
            "",
            &["did you mean `grid.densities`?"],
        ),
        (
            "kind = \"ring\"\nlenght_m = 1000\n",
            "",
            &["did you mean `length_m`?"],
        ),
        (
            "kind = \"ring\"\ncomposition = \"acc\"\nn = 4\n",
            "",
            &["applies to platoon compositions"],
        ),
        (
            "kind = \"ring\"\n[mobil]\npoliteness = -1\n",
            "t.toml:3:14: invalid `mobil.politeness` = -1",
            &[],
        ),
        (
            "kind = \"ring\"\n[lane_change]\nmodel = \"lc2013\"\n[lc2013]\ndecay_equal = 1.5\n",
            "t.toml:5:15: invalid `lc2013.decay_equal` = 1.5",
            &["in [0, 1]"],
        ),
        (
            "kind = \"ring\"\n[lane_change]\nmodel = \"mobil\"\n[lc2013]\nperiod_s = 0.2\n",
            "",
            &["`lane_change.model`"],
        ),
        ("kind = \"ring\"\nstart = \"flying\"\n", "", &["`start`"]),
        (
            "kind = \"ring_campaign\"\n[grid]\npairs = [[4, 0.5]]\nn = [4]\n",
            "",
            &["either `grid.pairs` or `grid.n`/`grid.r`"],
        ),
    ];
    for (text, start, parts) in cases {
        assert_rejected(text, start, parts);
    }
}

/// The shipped ring files and the two fuzz bases, as (name, text).
fn ring_files() -> Vec<(String, String)> {
    let mut files: Vec<(String, String)> = shipped_scenarios()
        .into_iter()
        .filter(|n| n.starts_with("ring_"))
        .map(|n| {
            let text = fs::read_to_string(scenario(&n)).unwrap();
            (n, text)
        })
        .collect();
    assert!(files.len() >= 4, "{files:?}");
    files.push(("ring_rich.toml".into(), RING_RICH.into()));
    files.push(("ring_one.toml".into(), RING_ONE.into()));
    files
}

#[test]
fn resolved_ring_files_load_back_identically() {
    for (name, text) in ring_files() {
        let file = parse_str(&text, &name).unwrap();
        let ScenarioFile::Ring(ring) = &file else {
            panic!("{name}: a ring file");
        };
        let resolved = assert_resolved_round_trip(&file, &name);
        // every set-up key spelled out, the file-level keys of its kind
        for key in ["length_m = ", "warmup_s = ", "[eidm]", "[output]"] {
            assert!(resolved.contains(key), "{name}: `{key}`\n{resolved}");
        }
        // the lane-change model with its parameters: MOBIL's table, or LC2013's
        assert!(
            resolved.contains("[mobil]")
                || (resolved.contains("[lane_change]") && resolved.contains("[lc2013]")),
            "{name}: the lane-change model\n{resolved}"
        );
        let single: &[&str] = &["composition = ", "density_per_km = ", "seed = "];
        let campaign: &[&str] = &["chunk_size = ", "[grid]", "densities = ", "seeds = "];
        let (present, absent) = if ring.is_single() {
            (single, campaign)
        } else {
            (campaign, single)
        };
        for key in present {
            assert!(resolved.contains(key), "{name}: `{key}`\n{resolved}");
        }
        for key in absent {
            assert!(!resolved.contains(key), "{name}: no `{key}`\n{resolved}");
        }
    }
    // a grid of pairs writes the pairs, not `n` and `r`
    let resolved = assert_resolved_round_trip(
        &parse_str(RING_RICH, "ring_rich.toml").unwrap(),
        "ring_rich.toml",
    );
    let table: toml::Table = toml::from_str(&resolved).unwrap();
    let grid = table["grid"].as_table().unwrap();
    assert_eq!(grid["pairs"], toml::Value::try_from([(3, 0.5)]).unwrap());
    assert!(
        !grid.contains_key("n") && !grid.contains_key("r"),
        "{grid:?}"
    );
}

#[test]
fn validate_resolved_prints_ring_files_loadably() {
    let dir = TempDir::new("cli-ring", "resolved");
    fs::create_dir_all(dir.path()).unwrap();
    let files: Vec<_> = ring_files()
        .into_iter()
        .map(|(name, text)| {
            let path = dir.path().join(name);
            fs::write(&path, text).unwrap();
            path
        })
        .collect();
    assert_validate_prints_resolved(&files);
}

#[test]
fn ring_commands_dispatch_guard_and_merge() {
    let dir = TempDir::new("cli-ring", "cmd");
    let a = dir.path().join("a");
    let out = a.to_str().unwrap();
    let file = "scenarios/ring_smoke.toml";
    assert!(mixplat_fails(&["run", file, "--out", out]).contains("mixplat sweep"));
    assert!(!a.exists());
    mixplat_ok(&["sweep", file, "--out", out]);
    assert!(a.join("runs.csv").exists());
    let again = mixplat_ok(&["sweep", file, "--out", out]);
    assert!(again.contains("(0 computed, "), "{again}");
    let merged = dir.path().join("m");
    let m = merged.to_str().unwrap();
    // the manifest describes the campaign: no file needed (the old flag still accepted)
    mixplat_ok(&["merge", out, "--out", m]);
    for f in ["runs.csv", "volatility.csv", "ring.json"] {
        assert_eq!(
            fs::read(a.join(f)).unwrap(),
            fs::read(merged.join(f)).unwrap(),
            "{f}"
        );
    }
    let again = dir.path().join("m2");
    mixplat_ok(&[
        "merge",
        out,
        "--out",
        again.to_str().unwrap(),
        "--campaign",
        file,
    ]);
}

#[test]
fn trace_output_streams_every_sample_and_matches_the_in_memory_trace() {
    let dir = TempDir::new("cli-ring", "trace");
    let text = "kind = \"braking\"\nconfigs = [\"-PLP\"]\nstart_s = 2.0\n[scenario]\nmax_duration_s = 5.0\n[output]\nsvg = false\ntrace = true\n";
    let Ok(ScenarioFile::Experiment(exp)) = parse_str(text, "traced.toml") else {
        panic!("an experiment");
    };
    let outcome = mixplat::config_file::run_experiment(&exp, dir.path(), false).unwrap();
    let path = dir.path().join("trace_-PLP.csv");
    assert_eq!(outcome.written.last(), Some(&path));
    let csv = fs::read_to_string(&path).unwrap();
    // the in-memory trace of the same run
    let mut setup = exp.setup.clone();
    setup.record_trace = true;
    let run = mixplat::PlatoonSimulation::new(&setup, &exp.configs[0])
        .unwrap()
        .run();
    let tr = run.trace.unwrap();
    let mut expected = String::from("time_s,vehicle,lane,x,v,a,u,gap\n");
    for (k, t) in tr.time_s.iter().enumerate() {
        for (i, s) in tr.states[k].iter().enumerate() {
            let gap = tr.gaps[k][i];
            let gap = if gap.is_nan() {
                String::new()
            } else {
                gap.to_string()
            };
            expected.push_str(&format!(
                "{t},{i},0,{},{},{},{},{gap}\n",
                s.position, s.speed, s.acceleration, s.command
            ));
        }
    }
    assert!(csv == expected, "trace differs from the in-memory trace");
    // no temporary file left behind
    let names: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
}

#[test]
fn an_unfinished_trace_leaves_nothing_behind() {
    let dir = TempDir::new("cli-ring", "trace-abandon");
    let path = dir.path().join("t.csv");
    {
        let file = mixplat::output::trace::TraceFile::create(&path).unwrap();
        let mut sink = file.clone();
        mixplat::kernel::Observer::on_sample(
            &mut sink,
            &mixplat::kernel::StepView {
                time: mixplat::sim_core::SimTime::ZERO,
                states: &[Default::default()],
                gaps: &[f64::NAN],
                lanes: &[],
            },
        );
        // dropped without finish: an error path
    }
    assert!(!path.exists());
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn v0_tracks_a_custom_leader_profile() {
    use mixplat::platoon::profile::LeaderProfile;
    let profile =
        LeaderProfile::parse_csv("time_s,speed_kmh\n0,100\n10,80\n20,80\n30,110\n", "p.csv")
            .unwrap();
    let mut setup = mixplat::PlatoonSetup::new(mixplat::ScenarioKind::Sinusoidal);
    setup.start_s = 5.0;
    if let mixplat::Scenario::Sinusoidal(p) = &mut setup.scenario {
        p.duration_s = 40.0;
    }
    setup.record_trace = true;
    let mut sim = mixplat::PlatoonSimulation::new(&setup, &"-PLG".parse().unwrap()).unwrap();
    sim.set_leader_profile(&profile);
    let run = sim.run();
    assert!(run.summary.collision.is_none());
    let tr = run.trace.unwrap();
    let (mut worst, mut plateau): (f64, f64) = (0.0, 0.0);
    for (k, &t) in tr.time_s.iter().enumerate() {
        let m = t - setup.start_s;
        let err = (tr.states[k][0].speed - profile.speed_at(m)).abs();
        if m >= 3.0 {
            worst = worst.max(err);
        }
        if (16.0..=20.0).contains(&m) {
            plateau = plateau.max(err);
        }
    }
    // feed-forward + CC: the first-order lag (τ = 0.5 s) costs about slope·τ at a corner
    // of the profile, and the CC term removes it within seconds
    assert!(worst < 0.35, "worst tracking error {worst} m/s");
    assert!(plateau < 0.05, "plateau tracking error {plateau} m/s");
}

#[test]
fn a_single_ring_run_writes_its_trace_and_leaves_runs_csv_alone() {
    let base = "kind = \"ring\"\nlength_m = 500.0\nlanes = 1\ndensity_per_km = 10.0\n\
                warmup_s = 1.0\nmeasure_s = 1.0\ndt_s = 0.1\n[output]\nvolatility = false\n";
    let plain_dir = TempDir::new("cli-ring", "trace-off");
    let traced_dir = TempDir::new("cli-ring", "trace-on");
    let Ok(ScenarioFile::Ring(plain)) = parse_str(base, "plain.toml") else {
        panic!("a ring file");
    };
    let traced_text = format!("{base}trace = true\n");
    let Ok(ScenarioFile::Ring(traced)) = parse_str(&traced_text, "traced.toml") else {
        panic!("a ring file with a trace");
    };
    assert!(traced.output.trace);
    let a = run_ring(&plain, plain_dir.path(), &quiet()).unwrap();
    let b = run_ring(&traced, traced_dir.path(), &quiet()).unwrap();
    assert!(!plain_dir.path().join("trace.csv").exists());
    let trace_path = traced_dir.path().join("trace.csv");
    assert!(b.files.contains(&trace_path), "{:?}", b.files);
    assert_eq!(a.campaign.rows, b.campaign.rows);
    assert_eq!(
        fs::read(plain_dir.path().join("runs.csv")).unwrap(),
        fs::read(traced_dir.path().join("runs.csv")).unwrap()
    );

    let setup = traced.campaign.jobs[0].setup(&traced.campaign.base);
    let n = setup.vehicle_count();
    assert_eq!(n, 5);
    let o = RingSimulation::new(&setup).unwrap().run();
    let csv = fs::read_to_string(&trace_path).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("time_s,vehicle,lane,x,v,a,u,gap"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len() as u64, n as u64 * (o.steps + 1));
    for (k, block) in rows.chunks(n).enumerate() {
        for (i, r) in block.iter().enumerate() {
            assert_eq!(r.len(), 8, "{r:?}");
            assert_eq!(r[0], block[0][0], "one time per sample");
            assert_eq!(r[1], i.to_string());
            assert_eq!(r[2], "0");
            let x: f64 = r[3].parse().unwrap();
            assert!((0.0..500.0).contains(&x), "x = {x}");
            let gap: f64 = r[7].parse().unwrap();
            assert!(gap > 0.0 && gap < 500.0, "gap = {gap}");
        }
        let t: f64 = block[0][0].parse().unwrap();
        assert!((t - 0.1 * k as f64).abs() < 1e-9, "t = {t} at sample {k}");
    }
    // no temporary file left next to the outputs
    let stray: Vec<_> = fs::read_dir(traced_dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
    // ring campaigns still reject the trace
    assert_rejected(
        "kind = \"ring_campaign\"\n[output]\ntrace = true\n",
        "",
        &["`output.trace = true`", "not yet supported"],
    );
}
