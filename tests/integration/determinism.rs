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
