//! The kernel layer seen from outside: observers and a law's non-finite output.

use std::sync::{Arc, Mutex};

use mixplat::kernel::{Finish, Observer, StepView, Tick};
use mixplat::ring::{Composition, RingSetup, RingSimulation};
use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
use vehicles::{ControlInputs, Controller, DataNeeds, EquilibriumGap};

/// A radar-only constant-time-gap law (0 at its equilibrium gap) that returns `bad`
/// from `from_s` on.
struct FailsAt {
    from_s: f64,
    bad: f64,
}

impl Controller for FailsAt {
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        if inputs.time_s >= self.from_s {
            return self.bad;
        }
        let Some(radar) = inputs.radar else {
            return 0.0;
        };
        let v = inputs.ego.speed;
        0.3 * (radar.gap - 2.0 - 0.8 * v) + (radar.speed - v)
    }

    fn data_needs(&self) -> DataNeeds {
        DataNeeds {
            radar: true,
            ..DataNeeds::default()
        }
    }

    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        EquilibriumGap::Gap(2.0 + 0.8 * speed)
    }

    fn letter(&self) -> char {
        'X'
    }
}

/// What an observer saw, shared with the test.
#[derive(Debug, Default)]
struct Seen {
    samples: u64,
    ticks: u64,
    finish: Vec<Finish>,
}

#[derive(Clone, Default)]
struct Probe(Arc<Mutex<Seen>>);

impl Observer for Probe {
    fn on_sample(&mut self, _view: &StepView<'_>) {
        self.0.lock().unwrap().samples += 1;
    }
    fn on_tick(&mut self, _view: &StepView<'_>, tick: &Tick<'_>) {
        assert!(tick.commands.iter().all(|u| u.is_finite()));
        self.0.lock().unwrap().ticks += 1;
    }
    fn on_finish(&mut self, end: &Finish) {
        self.0.lock().unwrap().finish.push(*end);
    }
}

/// A user law returning NaN (or ±∞) from t = 2 s on stops the run at that tick with
/// an error naming the vehicle and the time; nobody moved at that tick, and the run's
/// metrics are not those of a normal end.
#[test]
fn a_non_finite_law_output_stops_the_run_and_names_vehicle_and_time() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let setup = PlatoonSetup::new(ScenarioKind::Braking);
        let mut sim = PlatoonSimulation::new(&setup, &"-AAA".parse().unwrap()).unwrap();
        sim.replace_controller(2, Box::new(FailsAt { from_s: 2.0, bad }))
            .unwrap();
        let probe = Probe::default();
        sim.add_observer(Box::new(probe.clone()));
        let out = sim.run();
        let f = out.failure.expect("the run failed");
        assert_eq!(f.vehicle.index(), 2);
        assert_eq!(f.time_s, 2.0, "the first tick at t >= 2 s, dt = 10 ms");
        assert!(f.value.is_nan() == bad.is_nan() && (bad.is_nan() || f.value == bad));
        let text = f.to_string();
        assert!(text.contains("V2") && text.contains("t = 2 s"), "{text}");
        // ticks at 0, 0.01, …, 1.99 ran; the one at 2 s did not move anybody
        assert_eq!(out.summary.steps, 200);
        assert_eq!(out.summary.end_time_s, 2.0);
        assert!(out.summary.collision.is_none());
        let seen = probe.0.lock().unwrap();
        assert_eq!((seen.samples, seen.ticks), (201, 200));
        assert_eq!(seen.finish.len(), 1);
        let g = seen.finish[0]
            .failure
            .expect("the observers hear of the failure");
        assert_eq!((g.vehicle, g.time_s), (f.vehicle, f.time_s));
        assert!(!seen.finish[0].collided);
    }
}

/// A user observer on the ring sees one sample per control step, one tick per step
/// moved, and the end once.
#[test]
fn ring_observers_see_every_control_step() {
    let setup = RingSetup {
        length_m: 600.0,
        density_per_km: 20.0,
        composition: Composition::Acc,
        warmup_s: 1.0,
        measure_s: 2.0,
        dt_s: 0.1,
        ..RingSetup::default()
    };
    let mut sim = RingSimulation::new(&setup).unwrap();
    let probe = Probe::default();
    sim.add_observer(Box::new(probe.clone()));
    let out = sim.run();
    assert!(out.collision.is_none() && out.failure.is_none());
    let seen = probe.0.lock().unwrap();
    // steps at 0, 0.1, …, 2.9 move the ring; the sample at 3 s ends it
    assert_eq!(out.steps, 30);
    assert_eq!((seen.samples, seen.ticks), (31, 30));
    assert_eq!(seen.finish.len(), 1);
    assert_eq!(seen.finish[0].time.as_secs_f64(), 3.0);
}

/// A user law on the ring returning NaN from t = 2 s on: the outcome names the vehicle
/// and the tick, the run stops after that tick with no throughput and no mean speed
/// (the same ring with the law never failing has both), and its `runs.csv` row reads
/// `failed` where a clean run reads `false`.
#[test]
fn a_non_finite_law_output_on_the_ring_is_a_failure_without_throughput() {
    use mixplat::output::ring::{runs_lines, RunRow};

    let setup = RingSetup {
        length_m: 600.0,
        density_per_km: 20.0,
        composition: Composition::Acc,
        warmup_s: 1.0,
        measure_s: 2.0,
        dt_s: 0.1,
        ..RingSetup::default()
    };
    let run = |from_s: f64| {
        let mut sim = RingSimulation::with_controllers(&setup, |v| {
            (v.id.index() == 3).then(|| {
                Box::new(FailsAt {
                    from_s,
                    bad: f64::NAN,
                }) as Box<dyn Controller + Send>
            })
        })
        .unwrap();
        let probe = Probe::default();
        sim.add_observer(Box::new(probe.clone()));
        (sim.run(), probe)
    };
    let (clean, _) = run(f64::INFINITY);
    assert!(clean.failure.is_none() && clean.collision.is_none());
    assert!(clean.throughput_vph.is_some() && clean.mean_speed_kmh.is_some());

    let (out, probe) = run(2.0);
    let f = out.failure.expect("the run failed");
    assert_eq!(f.vehicle.index(), 3);
    assert!(f.value.is_nan());
    // ticks are at k · 0.1 s: the first at or after 2 s is the 21st (k = 20)
    assert!((f.time_s - 2.0).abs() < 1e-9, "{}", f.time_s);
    assert!(f.to_string().contains("V3"), "{f}");
    assert!(out.collision.is_none());
    assert_eq!(out.throughput_vph, None);
    assert_eq!(out.mean_speed_kmh, None);
    // the run stops after the failing tick (k = 0..=20 moved), before the end at 3 s
    assert_eq!(out.steps, 21);
    assert!(out.end_time_s < setup.warmup_s + setup.measure_s);
    let seen = probe.0.lock().unwrap();
    assert_eq!(seen.finish.len(), 1);
    let g = seen.finish[0].failure.expect("the observers hear of it");
    assert_eq!(g.vehicle, f.vehicle);
    assert!(!seen.finish[0].collided);

    let rows: Vec<RunRow> = [&clean, &out]
        .iter()
        .map(|o| RunRow::new(&setup.composition, setup.density_per_km, setup.seed, o))
        .collect();
    let lines = runs_lines(&rows).unwrap();
    let cells: Vec<Vec<&str>> = lines.lines().map(|l| l.split(',').collect()).collect();
    // composition,n,r,density,seed,throughput_vph,free_flow_vph,collided,collision_time_s,mean_speed_kmh,
    // lane_changes_per_vehicle, …
    assert_eq!(cells[0][7], "false");
    assert!(!cells[0][5].is_empty());
    assert_eq!((cells[1][5], cells[1][7], cells[1][8]), ("", "failed", ""));
    // the failed run still reports the lane changes of the time it ran
    assert_eq!(
        cells[1][10],
        out.lanes.changes_per_vehicle.to_string(),
        "{lines}"
    );
}

/// A study whose user law returns NaN has no metrics: it returns
/// `StudyError::Controller` naming the configuration and the vehicle.
#[test]
fn a_non_finite_law_output_in_a_study_is_a_study_error() {
    use mixplat::platoon::study::{run_study_with_laws, StudyError, UserLaws};

    let setup = PlatoonSetup::new(ScenarioKind::Braking);
    let laws = UserLaws::new(|_, i| {
        (i == 2).then(|| {
            Box::new(FailsAt {
                from_s: 2.0,
                bad: f64::NAN,
            }) as Box<dyn Controller + Send>
        })
    });
    let err = run_study_with_laws(&setup, &["-AAA".parse().unwrap()], &laws).unwrap_err();
    match &err {
        StudyError::Controller { config, failure } => {
            assert_eq!(config, "-AAA");
            assert_eq!(failure.vehicle.index(), 2);
            assert_eq!(failure.time_s, 2.0);
        }
        other => panic!("not a controller failure: {other:?}"),
    }
    assert!(err.to_string().contains("-AAA"), "{err}");
}
