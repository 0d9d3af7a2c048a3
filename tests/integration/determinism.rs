//! Same configuration and seed → bit-identical outputs.

use mixplat::output::{configs_csv, vehicles_csv};
use mixplat::platoon::study::run_study;
use mixplat::{PlatoonSetup, ScenarioKind};
use vehicles::topology::{parse_alphabet, AllConfigurations};

#[test]
fn same_seed_gives_identical_csv() {
    let configs: Vec<_> = AllConfigurations::new(3, &parse_alphabet("PLG").unwrap()).collect();
    let setup = PlatoonSetup {
        seed: 42,
        ..PlatoonSetup::new(ScenarioKind::Braking)
    };
    let a = run_study(&setup, &configs).unwrap();
    let b = run_study(&setup, &configs).unwrap();
    assert_eq!(
        configs_csv(&a.configs).unwrap(),
        configs_csv(&b.configs).unwrap()
    );
    assert_eq!(
        vehicles_csv(&a.configs).unwrap(),
        vehicles_csv(&b.configs).unwrap()
    );
    // a different seed changes the beacon phases, and so the numbers
    let c = run_study(&PlatoonSetup { seed: 43, ..setup }, &configs).unwrap();
    assert_ne!(
        vehicles_csv(&a.configs).unwrap(),
        vehicles_csv(&c.configs).unwrap()
    );
}

/// V0's instruction changed between `run_until` calls acts from the next tick: a lower
/// CC set point brings V0 down at the CC's deceleration bound (less the powertrain lag)
/// and the platoon settles at the new speed, each follower at its law's equilibrium gap;
/// `gaps()` reads what the trace would.
#[test]
fn a_leader_instruction_between_steps_changes_the_run() {
    use mixplat::vehicles::LeaderMode;
    use mixplat::PlatoonSimulation;
    let setup = PlatoonSetup {
        start_s: 1000.0, // no scenario instruction within the test
        ..PlatoonSetup::new(ScenarioKind::Braking)
    };
    let v = setup.cruise_speed();
    let mut sim = PlatoonSimulation::new(&setup, &"-AA".parse().unwrap()).unwrap();
    sim.run_until(1.0);
    assert!(
        (sim.states()[0].speed - v).abs() < 1e-9,
        "cruising until told"
    );
    sim.set_leader_mode(LeaderMode::Cruise {
        desired_speed: v - 5.0,
    });
    sim.run_until(2.0);
    let drop = v - sim.states()[0].speed;
    let bound = setup.controllers.acc.cc.max_decel;
    assert!(
        drop > 0.5 && drop < bound,
        "one second later: {drop} m/s slower"
    );
    sim.run_until(120.0);
    let acc = setup.controllers.acc;
    let gaps = sim.gaps();
    for (i, s) in sim.states().iter().enumerate() {
        assert!((s.speed - (v - 5.0)).abs() < 1e-6, "V{i} at {}", s.speed);
    }
    assert!(gaps[0].is_nan());
    for &g in &gaps[1..] {
        assert!((g - (acc.standstill_m + acc.headway_s * (v - 5.0))).abs() < 1e-4);
    }
}

/// Cutting a run into `run_until` pieces (irregular horizons, some between ticks, some
/// repeated) and finishing it gives the same outcome, bit for bit, as one `run()`: with
/// delayed, lossy beacons in flight across the cuts, GSBL's δ recorded and the trace on.
/// Also: the clock reads the last event run, and a finished run stays finished.
#[test]
fn stepping_a_platoon_run_changes_nothing() {
    use mixplat::net_models::{
        BernoulliParams, ChannelSpec, ConstantDelayParams, DelaySpec, LossSpec,
    };
    use mixplat::PlatoonSimulation;
    for kind in [ScenarioKind::Braking, ScenarioKind::Sinusoidal] {
        let setup = PlatoonSetup {
            seed: 7,
            record_trace: true,
            channel: ChannelSpec {
                loss: LossSpec::Bernoulli(BernoulliParams { loss: 0.2 }),
                delay: DelaySpec::Constant(ConstantDelayParams { delay_s: 0.035 }),
            },
            ..PlatoonSetup::new(kind)
        };
        let config = "-GPLGA".parse().unwrap();
        let whole = PlatoonSimulation::new(&setup, &config).unwrap().run();
        let mut sim = PlatoonSimulation::new(&setup, &config).unwrap();
        assert_eq!(sim.time_s(), 0.0);
        let mut t = 0.0;
        let mut pieces = 0;
        while !sim.is_finished() {
            // 0.013 s, then 0.5 s, ...: horizons that fall on and off the 10 ms grid
            t += if pieces % 2 == 0 { 0.013 } else { 0.5 };
            sim.run_until(t);
            sim.run_until(t);
            assert!(sim.time_s() <= t + 1e-12, "{} > {t}", sim.time_s());
            pieces += 1;
        }
        assert!(pieces > 10, "{kind:?}: only {pieces} pieces");
        let end = sim.time_s();
        sim.run_until(end + 10.0);
        assert_eq!(sim.time_s(), end, "a finished run does not move on");
        // compared as text: the trace's V0 gaps are NaN, which `==` never equals
        assert_eq!(
            format!("{:?}", sim.finish()),
            format!("{whole:?}"),
            "{kind:?}"
        );
    }
}
