//! Physical facts, each against an independently derived number.

use mixplat::{PlatoonSetup, PlatoonSimulation, Scenario, ScenarioKind, SinusoidalParams};
use vehicles::Configuration;

const V: f64 = 100.0 / 3.6;

fn cruise_setup(duration_s: f64) -> PlatoonSetup {
    PlatoonSetup {
        scenario: Scenario::Sinusoidal(SinusoidalParams {
            amplitude_kmh: 0.0,
            duration_s,
            ..SinusoidalParams::default()
        }),
        record_trace: true,
        ..PlatoonSetup::default()
    }
}

fn config(s: &str) -> Configuration {
    s.parse().unwrap()
}

/// At constant 100 km/h each homogeneous platoon holds its equilibrium gap
/// (ACC 2 + 1.2 v = 35.33 m, PLOEG 2 + 0.5 v = 15.89 m, PATH 5 m, GSBL 5 m) within 1 cm for 60 s.
#[test]
fn homogeneous_platoons_hold_their_equilibrium_gap() {
    let setup = cruise_setup(60.0);
    for (c, gap) in [
        ("-AAAA", 2.0 + 1.2 * V),
        ("-LLLL", 2.0 + 0.5 * V),
        ("-PPPP", 5.0),
        ("-GGGG", 5.0),
    ] {
        let out = PlatoonSimulation::new(&setup, &config(c)).unwrap().run();
        let trace = out.trace.unwrap();
        assert!(
            *trace.time_s.last().unwrap() >= 65.0 - 1e-9,
            "{c} ran 60 s past t0"
        );
        for (k, gaps) in trace.gaps.iter().enumerate() {
            for (i, g) in gaps.iter().enumerate().skip(1) {
                assert!(
                    (g - gap).abs() < 0.01,
                    "{c}: V{i} gap {g} at t = {} (expected {gap})",
                    trace.time_s[k]
                );
            }
        }
        assert!(out.summary.collision.is_none());
    }
}

/// GSBL with a follower keeps its follower's gap: `-GGL` starts and stays at 3 × 15.89 m.
#[test]
fn gsbl_run_takes_the_gap_of_the_car_behind() {
    let out = PlatoonSimulation::new(&cruise_setup(20.0), &config("-GGL"))
        .unwrap()
        .run();
    let trace = out.trace.unwrap();
    let ploeg_gap = 2.0 + 0.5 * V;
    for gaps in [&trace.gaps[0], trace.gaps.last().unwrap()] {
        for g in &gaps[1..] {
            assert!((g - ploeg_gap).abs() < 0.01, "{gaps:?}");
        }
    }
}

/// H = 1.2 s ≥ 2τ = 1 s: the homogeneous ACC string does not amplify max |a| from V1 to V3.
#[test]
fn acc_string_is_string_stable_in_the_sinusoidal_scenario() {
    let setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    let out = PlatoonSimulation::new(&setup, &config("-AAA"))
        .unwrap()
        .run();
    let peaks: Vec<f64> = out.summary.vehicles.iter().map(|v| v.max_abs_acc).collect();
    assert!(peaks[1] > 0.1, "the oscillation reached V1: {peaks:?}");
    assert!(peaks[2] <= peaks[1] && peaks[3] <= peaks[2], "{peaks:?}");
}

/// No homogeneous platoon collides when V0 brakes at 8 m/s² (N = 4 and 8).
#[test]
fn no_homogeneous_braking_run_collides() {
    let setup = PlatoonSetup::new(ScenarioKind::Braking);
    for n in [4, 8] {
        for letter in ['A', 'L', 'P', 'G'] {
            let c = format!("-{}", letter.to_string().repeat(n - 1));
            let out = PlatoonSimulation::new(&setup, &config(&c)).unwrap().run();
            assert!(
                out.summary.collision.is_none(),
                "{c}: {:?}",
                out.summary.collision
            );
            assert!(out.summary.vehicles.iter().all(|v| v.min_gap > 0.0), "{c}");
            // the window closed because everybody stopped, not at the 60 s limit
            assert!(
                out.summary.end_time_s < 5.0 + 30.0,
                "{c}: {}",
                out.summary.end_time_s
            );
        }
    }
}

/// A braking V0 broadcasts −8 while moving, then creeps at ≤ 1 mm/s (docs/model.md, *Bounds on the command*).
#[test]
fn braking_leader_stops_and_creeps() {
    let mut setup = PlatoonSetup::new(ScenarioKind::Braking);
    setup.record_trace = true;
    let out = PlatoonSimulation::new(&setup, &config("-A")).unwrap().run();
    let trace = out.trace.unwrap();
    let leader: Vec<_> = trace.states.iter().map(|s| s[0]).collect();
    // a moving step after the lag has settled commands exactly −8
    let moving = leader
        .iter()
        .zip(&trace.time_s)
        .find(|(s, t)| **t > 6.0 && s.speed > 1.0)
        .unwrap();
    assert_eq!(moving.0.command, -8.0);
    let last = leader.last().unwrap();
    assert!(last.speed <= 0.001 + 1e-12, "{last:?}");
}

/// A follower that ignores everything and keeps its speed.
struct Coast;

impl vehicles::Controller for Coast {
    fn desired_acceleration(&mut self, _: &vehicles::ControlInputs<'_>) -> f64 {
        0.0
    }
    fn data_needs(&self) -> vehicles::DataNeeds {
        vehicles::DataNeeds::default()
    }
    fn equilibrium_gap(&self, _: f64) -> vehicles::EquilibriumGap {
        vehicles::EquilibriumGap::Gap(10.0)
    }
}

/// A collision is a result: the run stops and names the vehicles. A coasting V1, 10 m
/// behind a V0 braking at 8 m/s² from 27.78 m/s, closes the gap in about 2 s (the lag
/// delays V0's deceleration by ~0.5 s).
#[test]
fn collision_is_reported_not_a_panic() {
    let setup = PlatoonSetup::new(ScenarioKind::Braking);
    let mut sim = PlatoonSimulation::new(&setup, &config("-A")).unwrap();
    sim.replace_controller(1, Box::new(Coast)).unwrap();
    let out = sim.run();
    let c = out.summary.collision.expect("collides");
    assert_eq!((c.rear.index(), c.front.index()), (1, 0));
    assert!(c.time_s > 6.0 && c.time_s < 8.0, "{c:?}");
    assert!(c.rear_speed > c.front_speed);
}

/// Bad input is an error naming the field, never a panic.
#[test]
fn bad_setup_names_the_field() {
    let mut setup = PlatoonSetup::new(ScenarioKind::Braking);
    setup.dt_s = f64::NAN;
    let e = PlatoonSimulation::new(&setup, &config("-P")).err().unwrap();
    assert!(e.to_string().contains("dt_s"), "{e}");
    // a step coarser than the ring's bound is refused in a platoon too
    let mut setup = PlatoonSetup::new(ScenarioKind::Braking);
    setup.dt_s = 0.5;
    let e = PlatoonSimulation::new(&setup, &config("-P")).err().unwrap();
    assert!(
        e.to_string().contains("dt_s") && e.to_string().contains("0.25"),
        "{e}"
    );
    setup.dt_s = 0.25;
    assert!(PlatoonSimulation::new(&setup, &config("-P")).is_ok());
    let mut setup = PlatoonSetup::new(ScenarioKind::Braking);
    setup.comm.offsets = Some(vec![3, 11]);
    let e = PlatoonSimulation::new(&setup, &config("-P")).err().unwrap();
    assert!(e.to_string().contains("comm.offsets"), "{e}");
    let e = PlatoonSimulation::new(&PlatoonSetup::default(), &config("PP"))
        .err()
        .unwrap();
    assert!(e.to_string().contains("V0"), "{e}");
}
