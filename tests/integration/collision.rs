//! Collided runs never look safe or comfortable: the crash is sampled (a minimum gap
//! below 0), every metric of a collided configuration is undefined (NaN, an empty CSV
//! cell), and a collided configuration is always a worst case, never a best.

use mixplat::metrics::ConfigMetrics;
use mixplat::output::{configs_csv, format_table, vehicles_csv, worst_cases};
use mixplat::platoon::study::{run_study_with_laws, StudyResult, UserLaws};
use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
use vehicles::{Configuration, ControlInputs, Controller, DataNeeds, EquilibriumGap};

/// A follower that ignores everything and keeps its speed: behind a braking leader it
/// drives into its predecessor.
struct Coast;

impl Controller for Coast {
    fn desired_acceleration(&mut self, _: &ControlInputs<'_>) -> f64 {
        0.0
    }
    fn data_needs(&self) -> DataNeeds {
        DataNeeds::default()
    }
    fn equilibrium_gap(&self, _: f64) -> EquilibriumGap {
        EquilibriumGap::Gap(10.0)
    }
}

fn braking(dt_s: f64) -> PlatoonSetup {
    PlatoonSetup {
        dt_s,
        record_trace: true,
        ..PlatoonSetup::new(ScenarioKind::Braking)
    }
}

/// The overlapping state is the run's last sample, at the collision time: the trace
/// ends on it, its gap is below 0 and it is the run's minimum gap; the sample before
/// it still had a gap of at least 0 (the crash happened in the last step). At the fine
/// default step and at the coarsest step a platoon accepts.
#[test]
fn the_crash_is_sampled_and_is_the_minimum_gap() {
    for dt_s in [0.01, 0.25] {
        let mut sim = PlatoonSimulation::new(&braking(dt_s), &config("-AA")).unwrap();
        sim.replace_controller(2, Box::new(Coast)).unwrap();
        let out = sim.run();
        let c = out.summary.collision.expect("V2 coasts into a braking V1");
        assert_eq!((c.rear.index(), c.front.index()), (2, 1));
        let trace = out.trace.as_ref().unwrap();
        let k = trace.time_s.len() - 1;
        assert_eq!(trace.time_s[k], c.time_s, "dt = {dt_s}");
        assert_eq!(out.summary.end_time_s, c.time_s);
        let crash_gap = trace.gaps[k][2];
        assert!(crash_gap < 0.0, "dt = {dt_s}: {crash_gap}");
        assert!(trace.gaps[k - 1][2] >= 0.0, "dt = {dt_s}");
        assert_eq!(out.summary.vehicles[2].min_gap, crash_gap, "dt = {dt_s}");
        // V0 and V1 never overlapped
        assert!(trace.gaps.iter().all(|g| g[1] >= 0.0));
        // one trace row per sample, one δ row per control tick: the crash sample has none
        assert_eq!(trace.delta.len(), k);
    }
}

fn config(s: &str) -> Configuration {
    s.parse().unwrap()
}

/// A study of four configurations where only `-LP`'s V2 coasts (a user law given to that
/// configuration alone), so only `-LP` collides and the baselines stay clean.
fn study(dt_s: f64) -> StudyResult {
    let laws = UserLaws::new(|c, i| {
        (c.to_string() == "-LP" && i == 2).then(|| Box::new(Coast) as Box<dyn Controller + Send>)
    });
    let configs: Vec<Configuration> = ["-PL", "-LP", "-LL", "-PP"]
        .iter()
        .map(|c| config(c))
        .collect();
    let setup = PlatoonSetup {
        record_trace: false,
        ..braking(dt_s)
    };
    run_study_with_laws(&setup, &configs, &laws).unwrap()
}

fn row<'a>(result: &'a StudyResult, c: &str) -> &'a ConfigMetrics {
    result
        .configs
        .iter()
        .find(|m| m.config.to_string() == c)
        .unwrap()
}

/// Every metric of the collided configuration is undefined but its gaps, which show the
/// crash; its CSV cells are empty; it is the worst Δa(c) and the worst Δd(c), never the
/// best η, and the table says so.
#[test]
fn a_collided_configuration_has_no_metrics_and_is_always_the_worst() {
    let result = study(0.01);
    let lp = row(&result, "-LP");
    assert!(lp.collided);
    for others in ["-PL", "-LL", "-PP"] {
        let m = row(&result, others);
        assert!(!m.collided, "{}", m.config);
        for x in [m.delta_a, m.delta_a_peak, m.delta_d, m.eta] {
            assert!(x.is_finite(), "{m:?}");
        }
    }
    assert_undefined(lp);
    // V2 hit V1: its minimum gap is the crash, below 0; V1's gap stayed open
    assert!(lp.vehicles[1].min_gap < 0.0, "{:?}", lp.vehicles[1]);
    assert!(lp.vehicles[0].min_gap > 0.0);
    assert_eq!(
        (
            lp.delta_a_vehicle,
            lp.delta_a_peak_vehicle,
            lp.delta_d_vehicle
        ),
        (2, 2, 2)
    );
    // rankings: worst on both Δ criteria, never the best η
    let picks: Vec<(&str, String)> = worst_cases(&result.configs)
        .iter()
        .map(|(c, m)| (*c, m.config.to_string()))
        .collect();
    assert_eq!(picks[0], ("worst_delta_a", "-LP".to_owned()));
    assert_eq!(picks[1], ("worst_delta_d", "-LP".to_owned()));
    assert_eq!(picks[2].0, "best_eta");
    assert_ne!(picks[2].1, "-LP");
    let table = format_table(&result);
    assert!(table.contains("worst Δa(c): -LP (COLLIDED)"), "{table}");
    assert!(table.contains("worst Δd(c): -LP (COLLIDED)"), "{table}");
    assert!(!table.contains("best η: -LP"), "{table}");
    // CSVs: the collided row's metrics are empty cells, the `collided` cell says why
    let configs = configs_csv(&result.configs).unwrap();
    let line = configs
        .lines()
        .find(|l| l.starts_with("braking,3,-LP,"))
        .unwrap();
    assert_eq!(line, "braking,3,-LP,,2,,2,,2,,true");
    let vehicles = vehicles_csv(&result.configs).unwrap();
    let v2 = vehicles
        .lines()
        .find(|l| l.starts_with("braking,3,-LP,2,"))
        .unwrap();
    let cells: Vec<&str> = v2.split(',').collect();
    assert_eq!(cells[5..9], ["", "", "", ""], "{v2}");
    assert!(cells[9].parse::<f64>().unwrap() < 0.0, "{v2}");
}

/// Every metric but the gaps is NaN; the gap of the vehicle that crashed is below 0.
fn assert_undefined(m: &ConfigMetrics) {
    for x in [m.delta_a, m.delta_a_peak, m.delta_d, m.eta] {
        assert!(x.is_nan(), "{m:?}");
    }
    for v in &m.vehicles {
        assert!(v.delta_a.is_nan() && v.delta_a_peak.is_nan() && v.delta_d.is_nan());
        assert!(v.max_abs_acc.is_nan(), "not 0: {v:?}");
    }
    assert!(m.vehicles[m.delta_d_vehicle - 1].min_gap < 0.0, "{m:?}");
}

/// At the coarsest step a platoon accepts (0.25 s), every platoon of these but the ACC
/// string crashes in the braking by itself (measured: the laws react a quarter second
/// late to a gap of a few metres). The
/// collided configurations have no metrics, so none looks more comfortable than ACC
/// (a vehicle stopped by the crash before its peak would have a small max |a| and a
/// large positive Δa), none is a best, and each is listed as a worst case.
#[test]
fn at_a_coarse_step_collided_runs_look_neither_comfortable_nor_best() {
    let setup = PlatoonSetup {
        dt_s: 0.25,
        ..PlatoonSetup::new(ScenarioKind::Braking)
    };
    let configs: Vec<Configuration> = ["-PL", "-LP", "-LL", "-PP", "-AL", "-AA"]
        .iter()
        .map(|c| config(c))
        .collect();
    let result = mixplat::platoon::study::run_study(&setup, &configs).unwrap();
    let collided: Vec<&ConfigMetrics> = result.configs.iter().filter(|m| m.collided).collect();
    assert!(row(&result, "-PL").collided);
    assert!(
        collided.len() < result.configs.len(),
        "no clean run to compare"
    );
    for m in &collided {
        assert_undefined(m);
    }
    let picks = worst_cases(&result.configs);
    let best = picks.iter().find(|(c, _)| *c == "best_eta").unwrap().1;
    assert!(!best.collided, "{}", best.config);
    for m in &collided {
        assert!(
            picks
                .iter()
                .any(|(c, p)| *c != "best_eta" && p.config == m.config),
            "{} not listed as a worst case",
            m.config
        );
    }
    assert!(picks[0].1.collided && picks[1].1.collided);
}

/// A sweep's chunk that holds a collided configuration (empty metric cells) reads back
/// to its own bytes: a rerun reuses it, and the final files keep the empty cells.
#[test]
fn a_chunk_with_a_collided_configuration_is_reused() {
    use mixplat::campaign::sweep::{run_sweep, Sweep, SweepGroup};
    let setup = PlatoonSetup {
        dt_s: 0.25,
        ..PlatoonSetup::new(ScenarioKind::Braking)
    };
    let configs: Vec<Configuration> = ["-PL", "-AA"].iter().map(|c| config(c)).collect();
    let sweep = Sweep::new(vec![SweepGroup::new(setup, configs)], 1).unwrap();
    let dir = crate::common::TempDir::new("collision", "sweep");
    let first = run_sweep(&sweep, dir.path(), &crate::common::quiet()).unwrap();
    assert_eq!(first.chunks_computed, 2);
    let text = std::fs::read_to_string(dir.path().join("configs.csv")).unwrap();
    assert!(text.contains("braking,3,-PL,,1,,1,,1,,true"), "{text}");
    let again = run_sweep(&sweep, dir.path(), &crate::common::quiet()).unwrap();
    assert_eq!((again.chunks_computed, again.chunks_reused), (0, 2));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("configs.csv")).unwrap(),
        text
    );
}
