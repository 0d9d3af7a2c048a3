//! Lossy and delaying beacon channels plumbed through the single-platoon kernel.

use mixplat::net_models::{
    BernoulliParams, ChannelSpec, ConstantDelayParams, DelaySpec, DistancePdrParams,
    GilbertElliottParams, LossSpec, UniformJitterParams,
};
use mixplat::{
    PlatoonSetup, PlatoonSimulation, RunOutcome, Scenario, ScenarioKind, SinusoidalParams,
};

fn run(channel: ChannelSpec, config: &str) -> RunOutcome {
    run_kind(ScenarioKind::Braking, channel, config)
}

fn run_kind(kind: ScenarioKind, channel: ChannelSpec, config: &str) -> RunOutcome {
    let setup = PlatoonSetup {
        channel,
        ..PlatoonSetup::new(kind)
    };
    PlatoonSimulation::new(&setup, &config.parse().unwrap())
        .unwrap()
        .run()
}

fn bernoulli(loss: f64) -> ChannelSpec {
    ChannelSpec {
        loss: LossSpec::Bernoulli(BernoulliParams { loss }),
        ..ChannelSpec::default()
    }
}

/// Loss 0.5 on `-PPP`: of the beacons addressed to the followers (received + lost, zero
/// delay so none is in flight at the end), about half are lost: within 3σ of a
/// binomial(n, 0.5), σ = sqrt(n·0.25), the draws being independent of the dynamics.
/// Braking (the short run: with this seed V1 ends up hitting V0 at 6.53 s on stale
/// leader data, after 320 addressed beacons) and the 60 s sinusoid (~3200).
#[test]
fn bernoulli_half_loses_half_of_the_addressed_beacons() {
    for (kind, min_n) in [
        (ScenarioKind::Braking, 200.0),
        (ScenarioKind::Sinusoidal, 3000.0),
    ] {
        let out = run_kind(kind, bernoulli(0.5), "-PPP");
        let lost: u64 = out.beacons.iter().map(|c| c.lost).sum();
        let received: u64 = out.beacons.iter().map(|c| c.received).sum();
        let n = (lost + received) as f64;
        let sigma = (n * 0.25).sqrt();
        assert!(n > min_n, "{kind}: {n} beacons addressed");
        assert!(
            (lost as f64 - 0.5 * n).abs() <= 3.0 * sigma,
            "{kind}: lost {lost} of {n} (σ = {sigma})"
        );
        // V0 listens to nobody under PATH; every follower loses some and gets some
        assert_eq!(out.beacons[0].received + out.beacons[0].lost, 0);
        for c in &out.beacons[1..] {
            assert!(c.lost > 0 && c.received > 0, "{kind}: {c:?}");
        }
        // the ideal run is different (same senders, nothing lost)
        let ideal = run_kind(kind, ChannelSpec::default(), "-PPP");
        assert!(ideal.beacons.iter().all(|c| c.lost == 0));
        assert_ne!(ideal.summary, out.summary);
    }
}

/// Bernoulli loss 0 draws random numbers but drops nothing: the run equals the ideal
/// channel's exactly (summary, counters and data age).
#[test]
fn bernoulli_zero_equals_the_ideal_channel() {
    for config in ["-PPP", "-PLG", "-GGL"] {
        let ideal = run(ChannelSpec::default(), config);
        let zero = run(bernoulli(0.0), config);
        assert_eq!(ideal.summary, zero.summary, "{config}");
        assert_eq!(ideal.beacons, zero.beacons, "{config}");
        assert_eq!(ideal.data_age, zero.data_age, "{config}");
    }
}

/// Data age under the ideal channel, 10 Hz beacons, dt = 10 ms: a beacon is used from
/// the tick it is sent at, so ages cycle through 0, 0.01, …, 0.09 s (mean 0.045, max 0.09).
/// A constant 50 ms delay (a whole number of steps) shifts every age by exactly 0.05 s.
/// With loss 0.5 (on the 60 s sinusoid, which does not collide) the mean age is about one
/// interval larger, 0.145 s: at a tick, the number of intervals since the last received
/// beacon has P(k) = 0.5^(k+1), mean 1 (a loose band: the sample mean of ~650 beacon
/// intervals of geometric ages has σ ≈ 0.01 s).
#[test]
fn data_age_follows_the_channel() {
    let ideal = run(ChannelSpec::default(), "-PPP");
    assert_eq!(ideal.data_age[0].samples, 0);
    for a in &ideal.data_age[1..] {
        assert!(a.samples > 0);
        assert!((a.mean_s - 0.045).abs() < 1e-3, "{a:?}");
        assert!(a.max_s <= 0.09 + 1e-9, "{a:?}");
    }
    let delayed = run(
        ChannelSpec {
            delay: DelaySpec::Constant(ConstantDelayParams { delay_s: 0.05 }),
            ..ChannelSpec::default()
        },
        "-PPP",
    );
    for (d, i) in delayed.data_age[1..].iter().zip(&ideal.data_age[1..]) {
        assert!((d.mean_s - i.mean_s - 0.05).abs() < 1e-3, "{d:?} vs {i:?}");
        assert!((d.max_s - 0.14).abs() < 1e-9, "{d:?}");
    }
    let lossy = run_kind(ScenarioKind::Sinusoidal, bernoulli(0.5), "-PPP");
    for a in &lossy.data_age[1..] {
        assert!((0.11..0.18).contains(&a.mean_s), "{a:?}");
        assert!(a.max_s > 0.3, "{a:?}");
    }
}

/// A bursty, jittered channel from a scenario file: reproducible from the seed, and the
/// seed matters.
#[test]
fn channel_from_json_is_seeded() {
    let spec: ChannelSpec = serde_json::from_str(
        r#"{ "loss": { "model": "gilbert_elliott", "p_good_to_bad": 0.05 },
             "delay": { "model": "uniform_jitter", "min_s": 0.0, "max_s": 0.03 } }"#,
    )
    .unwrap();
    assert_eq!(
        spec.loss,
        LossSpec::GilbertElliott(GilbertElliottParams {
            p_good_to_bad: 0.05,
            ..GilbertElliottParams::default()
        })
    );
    assert_eq!(
        spec.delay,
        DelaySpec::UniformJitter(UniformJitterParams {
            min_s: 0.0,
            max_s: 0.03
        })
    );
    let with_seed = |seed| {
        let setup = PlatoonSetup {
            channel: spec,
            seed,
            comm: mixplat::CommSettings {
                offsets: Some(vec![3, 7, 1, 9]),
                ..mixplat::CommSettings::default()
            },
            ..PlatoonSetup::new(ScenarioKind::Braking)
        };
        PlatoonSimulation::new(&setup, &"-PLG".parse().unwrap())
            .unwrap()
            .run()
    };
    let (a, b, c) = (with_seed(5), with_seed(5), with_seed(6));
    assert_eq!(a, b);
    assert!(a.beacons.iter().map(|c| c.lost).sum::<u64>() > 0);
    assert_ne!(a.beacons, c.beacons);
}

/// A bad channel parameter is a set-up error naming the field.
#[test]
fn invalid_channel_is_a_setup_error() {
    let setup = PlatoonSetup {
        channel: bernoulli(1.5),
        ..PlatoonSetup::new(ScenarioKind::Braking)
    };
    let err = PlatoonSimulation::new(&setup, &"-PPP".parse().unwrap())
        .err()
        .expect("rejected");
    // named by the set-up's key, as a scenario file writes it
    assert_eq!(
        err.to_string(),
        "invalid `channel.loss.loss` = 1.5: expected a probability in [0, 1]"
    );
    let setup: PlatoonSetup =
        serde_json::from_str(r#"{ "channel": { "loss": { "model": "bernoulli", "loss": -1 } } }"#)
            .unwrap();
    assert!(setup.validate().is_err());
}

/// The distance PDR sees the link's distance. At a steady 100 km/h (amplitude 0; PATH
/// holds 5 m gaps, cars 4 m long) and with PDR = 0.5 at 15 m on a 0.2 m scale, `-PPP`'s
/// predecessor links (9 m, PDR = 1 − 9·10⁻¹⁴) always get through and the egoLeader links
/// of V2 and V3 (18 m, 27 m; PDR ≤ 3·10⁻⁷) never do. V1's egoLeader is its predecessor.
#[test]
fn distance_pdr_uses_the_link_distance() {
    let setup = PlatoonSetup {
        scenario: Scenario::Sinusoidal(SinusoidalParams {
            amplitude_kmh: 0.0,
            duration_s: 10.0,
            ..SinusoidalParams::default()
        }),
        channel: ChannelSpec {
            loss: LossSpec::DistancePdr(DistancePdrParams {
                d50_m: 15.0,
                steepness_m: 0.2,
            }),
            ..ChannelSpec::default()
        },
        ..PlatoonSetup::default()
    };
    let out = PlatoonSimulation::new(&setup, &"-PPP".parse().unwrap())
        .unwrap()
        .run();
    assert!(out.summary.collision.is_none());
    let b = &out.beacons;
    assert!(b[0].sent > 100);
    assert_eq!((b[1].received, b[1].lost), (b[0].sent, 0));
    for i in 2..4 {
        assert_eq!(
            (b[i].received, b[i].lost),
            (b[i - 1].sent, b[0].sent),
            "V{i}"
        );
    }
}

/// A sinusoidal run of `config` with the given beacon timing and channel.
fn run_comm(
    kind: ScenarioKind,
    comm: mixplat::CommSettings,
    channel: ChannelSpec,
    config: &str,
    trace: bool,
) -> RunOutcome {
    let setup = PlatoonSetup {
        comm,
        channel,
        record_trace: trace,
        ..PlatoonSetup::new(kind)
    };
    PlatoonSimulation::new(&setup, &config.parse().unwrap())
        .unwrap()
        .run()
}

fn plexe_every(steps: u32) -> mixplat::CommSettings {
    mixplat::CommSettings {
        interval_steps: steps,
        ..mixplat::CommSettings::default()
    }
}

/// Indices of the GSBL vehicles of a configuration.
fn gsbl_vehicles(config: &str) -> Vec<usize> {
    config
        .char_indices()
        .filter(|&(_, c)| c == 'G')
        .map(|(i, _)| i)
        .collect()
}

/// With a beacon from everyone at every control step and no delay, GSBL's received data
/// is its neighbours' true current state, so δ_i (control on received data minus control
/// on true data) vanishes at every step of the run, in both scenarios. Non-GSBL vehicles
/// report 0 with no samples.
#[test]
fn delta_is_zero_with_a_beacon_every_step() {
    let perfect = mixplat::CommSettings {
        mode: mixplat::CommMode::Perfect,
        ..mixplat::CommSettings::default()
    };
    for kind in [ScenarioKind::Sinusoidal, ScenarioKind::Braking] {
        for config in ["-GGGG", "-PGGL"] {
            let out = run_comm(kind, perfect.clone(), ChannelSpec::default(), config, true);
            let trace = out.trace.as_ref().unwrap();
            assert!(trace.delta.len() + 1 >= trace.time_s.len());
            let worst = trace
                .delta
                .iter()
                .flatten()
                .fold(0.0_f64, |m, d| m.max(d.abs()));
            assert!(worst < 1e-9, "{kind} {config}: max |δ| = {worst}");
            for i in gsbl_vehicles(config) {
                let d = out.delta[i];
                assert!(d.samples > 300, "{kind} {config} V{i}: {d:?}");
                assert!(
                    d.rms < 1e-9 && d.max_abs < 1e-9,
                    "{kind} {config} V{i}: {d:?}"
                );
            }
            for (i, c) in config.char_indices().filter(|&(_, c)| c != 'G') {
                assert_eq!(out.delta[i].samples, 0, "{config} V{i} ({c})");
                assert_eq!(out.delta[i].rms, 0.0);
            }
        }
    }
}

/// Plexe-style beacons with prediction, zero delay: the older the held data, the larger
/// the disturbance. RMS δ of every GSBL vehicle of `-GGGG` and `-PGGL` (sinusoidal) is
/// ~0 with a beacon every step (0.01 s), and strictly grows at 0.1 s and 0.5 s.
#[test]
fn delta_grows_with_the_beacon_interval() {
    for config in ["-GGGG", "-PGGL"] {
        let rms: Vec<Vec<f64>> = [1, 10, 50]
            .iter()
            .map(|&k| {
                let out = run_comm(
                    ScenarioKind::Sinusoidal,
                    plexe_every(k),
                    ChannelSpec::default(),
                    config,
                    false,
                );
                assert!(out.summary.collision.is_none(), "{config} every {k}");
                gsbl_vehicles(config)
                    .into_iter()
                    .map(|i| out.delta[i].rms)
                    .collect()
            })
            .collect();
        for (v, i) in gsbl_vehicles(config).into_iter().enumerate() {
            assert!(rms[0][v] < 1e-9, "{config} V{i}: {rms:?}");
            assert!(
                rms[0][v] < rms[1][v] && rms[1][v] < rms[2][v],
                "{config} V{i}: RMS δ at 0.01, 0.1, 0.5 s = {:?}",
                [rms[0][v], rms[1][v], rms[2][v]]
            );
        }
    }
}

/// Bernoulli loss 0, 0.3, 0.6 on 10 Hz beacons (sinusoidal): RMS δ of every GSBL vehicle,
/// averaged over seeds 1–4, strictly grows with the loss, and so do its lost beacons and
/// its largest data age. (A single run is not always monotone: V1 of `-GGGG` sits about
/// 5 m behind V0, where the override heuristic's close-gap rule switches it in and out
/// of Override on stale leader data, and whether that happens at a given loss depends on
/// the seed; averaging removes that noise.)
#[test]
fn delta_grows_with_loss() {
    for config in ["-GGGG", "-PGGL"] {
        let outs: Vec<Vec<RunOutcome>> = [0.0, 0.3, 0.6]
            .iter()
            .map(|&p| {
                (1..=4)
                    .map(|seed| {
                        let setup = PlatoonSetup {
                            channel: bernoulli(p),
                            seed,
                            ..PlatoonSetup::new(ScenarioKind::Sinusoidal)
                        };
                        PlatoonSimulation::new(&setup, &config.parse().unwrap())
                            .unwrap()
                            .run()
                    })
                    .collect()
            })
            .collect();
        for i in gsbl_vehicles(config) {
            let mean = |runs: &[RunOutcome], f: &dyn Fn(&RunOutcome) -> f64| {
                runs.iter().map(f).sum::<f64>() / runs.len() as f64
            };
            let rms: Vec<f64> = outs.iter().map(|r| mean(r, &|o| o.delta[i].rms)).collect();
            assert!(
                rms[0] < rms[1] && rms[1] < rms[2],
                "{config} V{i}: mean RMS δ at loss 0, 0.3, 0.6 = {rms:?}"
            );
            let lost: Vec<f64> = outs
                .iter()
                .map(|r| mean(r, &|o| o.summary.comm[i].beacons_lost as f64))
                .collect();
            assert!(
                lost[0] == 0.0 && lost[1] < lost[2],
                "{config} V{i}: {lost:?}"
            );
            let age: Vec<f64> = outs
                .iter()
                .map(|r| mean(r, &|o| o.summary.comm[i].max_age_s))
                .collect();
            assert!(age[0] < age[1] && age[1] < age[2], "{config} V{i}: {age:?}");
        }
    }
}

/// The run summary carries each vehicle's lost beacons, max data age and δ statistics
/// (what `vehicles.csv` reports), consistent with the outcome's own counters.
#[test]
fn run_summary_carries_the_communication_columns() {
    let out = run_kind(ScenarioKind::Sinusoidal, bernoulli(0.3), "-PLGP");
    let comm = &out.summary.comm;
    assert_eq!(comm.len(), 5);
    for (i, c) in comm.iter().enumerate() {
        assert_eq!(c.beacons_lost, out.beacons[i].lost, "V{i}");
        assert_eq!(c.max_age_s, out.data_age[i].max_s, "V{i}");
        assert_eq!(c.delta_rms, out.delta[i].rms, "V{i}");
        assert_eq!(c.delta_max, out.delta[i].max_abs, "V{i}");
    }
    assert!(comm[3].delta_rms > 0.0 && comm[3].delta_max >= comm[3].delta_rms);
    assert!(comm[1].beacons_lost > 0 && comm[4].beacons_lost > 0);
    assert_eq!((comm[1].delta_rms, comm[2].delta_max), (0.0, 0.0));
}

/// Synthetic bounded δ (GSBL only, off by default): with perfect communication δ_i is
/// exactly the synthetic draw, uniform on [−δ̄, δ̄] (RMS ≈ δ̄/√3 over ~6000 steps:
/// σ of the mean square ≈ δ̄²·0.30/√6000, a 2 % band on the RMS is > 5σ), seeded and
/// reproducible; other vehicles are untouched.
#[test]
fn synthetic_delta_is_bounded_and_seeded() {
    let with = |bound: f64, seed: u64| {
        let mut setup = PlatoonSetup {
            comm: mixplat::CommSettings {
                mode: mixplat::CommMode::Perfect,
                ..mixplat::CommSettings::default()
            },
            seed,
            record_trace: true,
            ..PlatoonSetup::new(ScenarioKind::Sinusoidal)
        };
        setup.controllers.gsbl.synthetic_delta_max = bound;
        PlatoonSimulation::new(&setup, &"-PGGL".parse().unwrap())
            .unwrap()
            .run()
    };
    let off = with(0.0, 1);
    let on = with(0.2, 1);
    let again = with(0.2, 1);
    assert_eq!((&on.summary, &on.delta), (&again.summary, &again.delta));
    assert_ne!(on.delta, with(0.2, 2).delta);
    for i in [2, 3] {
        assert!(off.delta[i].max_abs < 1e-9);
        let d = on.delta[i];
        assert!(d.max_abs <= 0.2 && d.max_abs > 0.19, "V{i}: {d:?}");
        let expected = 0.2 / 3.0_f64.sqrt();
        assert!((d.rms / expected - 1.0).abs() < 0.02, "V{i}: {d:?}");
    }
    let trace = on.trace.unwrap();
    assert!(trace.delta.iter().all(|d| d[1] == 0.0 && d[4] == 0.0));
    // a bad bound is a set-up error naming the field
    let mut setup = PlatoonSetup::default();
    setup.controllers.gsbl.synthetic_delta_max = -1.0;
    let err = setup.validate().unwrap_err().to_string();
    assert!(err.contains("gsbl.synthetic_delta_max"), "{err}");
}

/// Each directed link has its own random stream: the links V0 → V1 and V0, V1 → V2 lose
/// the same beacons whatever V3 runs (common random numbers across configurations).
#[test]
fn links_lose_the_same_beacons_whatever_the_other_vehicles_run() {
    let runs: Vec<RunOutcome> = ["-PPPP", "-PPPL", "-PPPG"]
        .iter()
        .map(|c| run_kind(ScenarioKind::Sinusoidal, bernoulli(0.3), c))
        .collect();
    for r in &runs {
        assert!(r.summary.collision.is_none());
    }
    for i in [1, 2] {
        let lost: Vec<u64> = runs.iter().map(|r| r.beacons[i].lost).collect();
        assert!(
            lost[0] > 0 && lost.iter().all(|&l| l == lost[0]),
            "V{i}: {lost:?}"
        );
    }
}

/// Switching δ off changes nothing but the δ statistics (δ is observed, not fed back).
#[test]
fn delta_recording_can_be_switched_off() {
    let setup = PlatoonSetup {
        channel: bernoulli(0.3),
        ..PlatoonSetup::new(ScenarioKind::Braking)
    };
    let config = "-PGGL".parse().unwrap();
    let on = PlatoonSimulation::new(&setup, &config).unwrap().run();
    let mut sim = PlatoonSimulation::new(&setup, &config).unwrap();
    sim.set_delta_recording(false);
    let off = sim.run();
    assert!(on.delta[2].samples > 0 && on.delta[2].rms > 0.0);
    assert!(off.delta.iter().all(|d| d.samples == 0 && d.rms == 0.0));
    assert_eq!(on.summary.vehicles, off.summary.vehicles);
    assert_eq!(on.summary.collision, off.summary.collision);
    assert_eq!((on.beacons, on.data_age), (off.beacons, off.data_age));
}
