//! The experiment registry: every registered kind is a TOML kind (loads with its
//! defaults, describes itself, writes a resolved file that loads back), the loader's
//! error messages list it, and the `worst_cases` experiment reproduces the campaign file
//! of the same job list byte for byte (from the library call and from `mixplat run`).

use std::fs;

use mixplat::campaign::sweep::run_sweep;
use mixplat::config_file::{parse_str, worst_cases_csv, ScenarioFile};
use mixplat::experiments::worst_cases::{run_with, WorstCasesParams};
use mixplat::experiments::{Experiment, ExperimentParams, Report as _, KINDS};
use mixplat::metrics::ConfigMetrics;
use mixplat::output::MetricKey;
use mixplat::platoon::study::run_study;
use mixplat::{PlatoonSetup, ScenarioKind};
use vehicles::topology::{parse_alphabet, AllConfigurations};
use vehicles::Configuration;

use crate::common::{mixplat_ok, quiet, TempDir};

#[test]
fn every_registered_kind_is_a_file_kind_with_its_defaults() {
    assert_eq!(
        KINDS,
        [
            "ego_leader",
            "beacon_loss",
            "string_stability",
            "exhaustive",
            "worst_cases"
        ]
    );
    for kind in KINDS {
        let file = parse_str(&format!("kind = \"{kind}\"\n"), "x.toml")
            .unwrap_or_else(|e| panic!("{kind}: {e}"));
        let ScenarioFile::Named(named) = &file else {
            panic!("{kind}: not a library experiment: {file:?}");
        };
        assert_eq!(named.params.kind(), *kind);
        assert_eq!(named.name, "x");
        assert!(
            file.describe().contains("`x`"),
            "{kind}: {}",
            file.describe()
        );
        let resolved = file.to_toml().unwrap();
        assert!(
            resolved.contains(&format!("kind = \"{kind}\"")),
            "{resolved}"
        );
        let back = parse_str(&resolved, "x.toml").unwrap();
        assert_eq!(back, file, "{kind}: the resolved file loads back");
    }
    let ScenarioFile::Named(wc) = parse_str("kind = \"worst_cases\"\n", "w.toml").unwrap() else {
        panic!("worst_cases");
    };
    assert_eq!(
        wc.params,
        ExperimentParams::WorstCases(WorstCasesParams::default())
    );
}

#[test]
fn loader_errors_list_every_registered_kind() {
    let unknown = parse_str("kind = \"worst_case\"\n", "bad.toml")
        .unwrap_err()
        .to_string();
    for kind in KINDS {
        assert!(unknown.contains(&format!("`{kind}`")), "{unknown}");
    }
    assert!(
        unknown.ends_with("(did you mean `worst_cases`?)"),
        "{unknown}"
    );
    let missing = parse_str("n = [4]\n", "bad.toml").unwrap_err().to_string();
    for kind in KINDS {
        assert!(missing.contains(&format!("\"{kind}\"")), "{missing}");
    }
    let err = parse_str("kind = \"worst_cases\"\nn = [4, 1]\n", "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("bad.toml:2:5: invalid `n` = 1: expected 2..=64"),
        "{err}"
    );
    let err = parse_str("kind = \"worst_cases\"\nalphabet = \"PL\"\n", "bad.toml")
        .unwrap_err()
        .to_string();
    assert_eq!(
        err,
        "bad.toml:2:1: unknown key `alphabet` (did you mean `alphabets`?)"
    );
}

#[test]
fn seeds_are_set_only_where_an_experiment_has_one() {
    let mut wc = ExperimentParams::from(WorstCasesParams::default());
    wc.set_seed(9).unwrap();
    let ExperimentParams::WorstCases(p) = &wc else {
        panic!("worst_cases");
    };
    assert_eq!(p.seed, 9);
    let mut ss = ExperimentParams::from(
        mixplat::experiments::stability_report::StringStabilityParams::default(),
    );
    assert!(ss.set_seed(9).unwrap_err().contains("no seed"));
}

/// The `worst_cases` experiment, the campaign file of the same grid and `mixplat run` on
/// a `kind = "worst_cases"` file write the same CSVs; its worst cases are the extremes
/// of `configs.csv`.
#[test]
fn worst_cases_experiment_reproduces_the_campaign_file() {
    let dir = TempDir::new("registry", "worst-cases");
    // N = 3: 9 configurations over {P, L, G} (more than 5: a sample of 5) and 4 over
    // {P, L} (all of them)
    let params = WorstCasesParams {
        scenarios: vec![ScenarioKind::Braking],
        n: vec![3],
        alphabets: vec!["PLG".into(), "PL".into()],
        sample: 5,
        exhaustive_max: 5,
        seed: 2,
        seeds: None,
        chunk_size: 3,
    };
    let lib = dir.path().join("lib");
    let outcome = run_with(&params, &lib, &quiet(), &mut |_| {}).unwrap();
    assert!(outcome.is_complete());
    assert!(outcome.report().contains("worst_cases.csv"));
    let rows = outcome.sweep.rows.clone().unwrap();

    let campaign_text = "kind = \"campaign\"\nchunk_size = 3\nseed = 2\n[grid]\n\
                         scenarios = [\"braking\"]\nn = [3]\nalphabets = [\"PLG\", \"PL\"]\n\
                         sample = 5\nexhaustive_max = 5\n";
    let ScenarioFile::Campaign(campaign) = parse_str(campaign_text, "wc.toml").unwrap() else {
        panic!("a campaign");
    };
    let swept = dir.path().join("sweep");
    let sweep = run_sweep(&campaign.sweep, &swept, &quiet()).unwrap();
    assert_eq!(sweep.rows.as_ref(), Some(&rows));
    let csv = fs::read_to_string(lib.join("worst_cases.csv")).unwrap();
    assert_eq!(csv, worst_cases_csv(&campaign, &rows));
    for name in ["configs.csv", "vehicles.csv"] {
        assert_eq!(
            fs::read(lib.join(name)).unwrap(),
            fs::read(swept.join(name)).unwrap(),
            "{name}"
        );
    }

    // the worst Δa(c) over {P, L} is the minimum of configs.csv over its 4 configurations
    let pl_rows: Vec<_> = rows
        .iter()
        .filter(|m| !m.config.to_string().contains('G'))
        .collect();
    assert_eq!(pl_rows.len(), 4);
    let worst = pl_rows
        .iter()
        .map(|m| m.delta_a)
        .fold(f64::INFINITY, f64::min);
    let line = csv
        .lines()
        .find(|l| l.starts_with("braking,3,PL,worst_delta_a,"))
        .unwrap();
    let delta_a: f64 = line.split(',').nth(5).unwrap().parse().unwrap();
    assert!((delta_a - worst).abs() < 1e-9, "{line} vs {worst}");
    assert_eq!(csv.lines().count(), 1 + 2 * 3);

    let file = dir.path().join("wc.toml");
    let resolved = parse_str(&toml_of(&params), file.to_str().unwrap()).unwrap();
    fs::write(&file, resolved.to_toml().unwrap()).unwrap();
    let run = dir.path().join("run");
    let stdout = mixplat_ok(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(stdout.contains("braking scenario, N = 3, alphabet PL (4 configurations"));
    let names = outputs_in(&lib);
    assert_eq!(names, outputs_in(&run));
    assert_eq!(names.len(), 4, "{names:?}");
    for name in &names {
        assert_eq!(
            fs::read(lib.join(name)).unwrap(),
            fs::read(run.join(name)).unwrap(),
            "{name}"
        );
    }
}

/// A `kind = "worst_cases"` file of `params`.
fn toml_of(params: &WorstCasesParams) -> String {
    let mut table = toml::Table::try_from(params).unwrap();
    table.insert("kind".into(), WorstCasesParams::KIND.into());
    toml::to_string(&table).unwrap()
}

/// The CSV and SVG files of a folder, sorted.
fn outputs_in(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".csv") || n.ends_with(".svg"))
        .collect();
    names.sort();
    names
}

/// `--seeds`: each configuration's min / median / max over the beacon-phase seeds are
/// values of single-seed runs of that configuration (the study of each seed, run here on
/// its own), and the picks rank the medians.
#[test]
fn worst_cases_over_seeds_report_each_seeds_own_values() {
    let dir = TempDir::new("registry", "worst-cases-seeds");
    let params = WorstCasesParams {
        scenarios: vec![ScenarioKind::Braking],
        n: vec![3],
        alphabets: vec!["PL".into()],
        seeds: Some(vec![1, 2]),
        chunk_size: 3,
        ..WorstCasesParams::default()
    };
    let mut printed = String::new();
    run_with(&params, dir.path(), &quiet(), &mut |s| printed.push_str(s)).unwrap();
    assert!(printed.contains("over 2 seeds"), "{printed}");
    // each seed's study, independently
    let configs: Vec<Configuration> =
        AllConfigurations::new(3, &parse_alphabet("PL").unwrap()).collect();
    let by_seed: Vec<Vec<ConfigMetrics>> = [1, 2]
        .iter()
        .map(|&seed| {
            let setup = PlatoonSetup {
                seed,
                ..PlatoonSetup::new(ScenarioKind::Braking)
            };
            run_study(&setup, &configs).unwrap().configs
        })
        .collect();
    let csv = fs::read_to_string(dir.path().join("worst_cases.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut criteria = Vec::new();
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        criteria.push(cells[col("criterion")].to_owned());
        let config: Configuration = cells[col("config")].parse().unwrap();
        assert_eq!(cells[col("seeds")], "2");
        let runs: Vec<&ConfigMetrics> = by_seed
            .iter()
            .map(|rows| rows.iter().find(|m| m.config == config).unwrap())
            .collect();
        assert!(runs.iter().all(|m| !m.collided), "{line}");
        let metrics: [(&str, MetricKey); 3] = [
            ("delta_a", |m| m.delta_a),
            ("delta_d", |m| m.delta_d),
            ("eta", |m| m.eta),
        ];
        for (name, key) in metrics {
            let value =
                |stat: &str| -> f64 { cells[col(&format!("{name}_{stat}"))].parse().unwrap() };
            let (min, median, max) = (value("min"), value("median"), value("max"));
            assert!(min <= median && median <= max, "{name}: {line}");
            let (v1, v2) = (key(runs[0]), key(runs[1]));
            assert_eq!(min, v1.min(v2), "{name} min: {line}");
            assert_eq!(max, v1.max(v2), "{name} max: {line}");
            assert!(median == v1 || median == v2, "{name} median: {line}");
        }
    }
    assert_eq!(criteria, ["worst_delta_a", "worst_delta_d", "best_eta"]);
    // the worst Δd pick has the lowest median (with two seeds: the lower value) of all
    let lowest = configs
        .iter()
        .min_by(|a, b| {
            let median = |c: &Configuration| {
                by_seed
                    .iter()
                    .map(|rows| rows.iter().find(|m| m.config == *c).unwrap().delta_d)
                    .fold(f64::INFINITY, f64::min)
            };
            median(a).total_cmp(&median(b))
        })
        .unwrap();
    let worst_d = csv.lines().nth(2).unwrap().split(',').nth(4).unwrap();
    assert_eq!(worst_d, lowest.to_string());
}
