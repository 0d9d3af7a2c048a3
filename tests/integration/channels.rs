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
/// Braking (the short run: with this seed V1 ends up hitting V0 at 6.55 s on stale
/// leader data, after 320 addressed beacons) and the 60 s sinusoid (~3900).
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
    assert!(err.to_string().contains("bernoulli.loss"), "{err}");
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
