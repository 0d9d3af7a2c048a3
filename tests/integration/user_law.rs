//! Adding a law without editing a crate file: a user's constant-time-gap law, defined
//! here, runs as the followers of a platoon study and of a sweep (configurations,
//! baselines, metrics)
//! and as platoon members and single ACC vehicles on the ring; a user's channel model
//! carries the ring's beacons.

use mixplat::campaign::sweep::{run_sweep, Sweep, SweepGroup};
use mixplat::campaign::CampaignError;
use mixplat::net_models::{Beacon, ChannelModel, Delivery, Link};
use mixplat::platoon::study::{run_study, run_study_with_laws, UserLaws};
use mixplat::ring::{Composition, Followers, LaneChangeSpec, RingSetup, RingSimulation, Start};
use mixplat::sim_core::{SimDuration, SimRng, VehicleId};
use mixplat::{PlatoonSetup, ScenarioKind};
use vehicles::{
    Configuration, ControlInputs, Controller, ControllerKind, DataNeeds, EquilibriumGap,
};

use crate::common::{quiet, TempDir};

/// Constant time gap on radar only, with a cruise control on the free road:
/// `u = min(k_c (v_des − v), k_g (g − s₀ − h v) + k_v (v_p − v))`. Its equilibrium gap is
/// `s₀ + h v`; at equilibrium (g = s₀ + h v, v_p = v) it commands 0.
#[derive(Debug, Clone, Copy)]
struct TimeGap {
    standstill_m: f64,
    headway_s: f64,
    gap_gain: f64,
    speed_gain: f64,
    cruise_gain: f64,
    desired_speed: f64,
}

impl TimeGap {
    fn new(desired_speed: f64) -> Self {
        Self {
            standstill_m: 3.0,
            headway_s: 1.0,
            gap_gain: 0.15,
            speed_gain: 0.8,
            cruise_gain: 0.4,
            desired_speed,
        }
    }

    fn gap_at(&self, v: f64) -> f64 {
        self.standstill_m + self.headway_s * v
    }
}

impl Controller for TimeGap {
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        let v = inputs.ego.speed;
        let cruise = self.cruise_gain * (self.desired_speed - v);
        match inputs.radar {
            Some(r) => cruise
                .min(self.gap_gain * (r.gap - self.gap_at(v)) + self.speed_gain * (r.speed - v)),
            None => cruise,
        }
    }

    fn data_needs(&self) -> DataNeeds {
        DataNeeds {
            radar: true,
            ..DataNeeds::default()
        }
    }

    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        EquilibriumGap::Gap(self.gap_at(speed))
    }

    fn letter(&self) -> char {
        'T'
    }
}

/// The user law in PATH's place (desired speed well above the cruise speed, as the
/// built-in followers' CC set points).
fn laws() -> UserLaws {
    UserLaws::new(|config, i| {
        (config.kind(i) == ControllerKind::Path)
            .then(|| Box::new(TimeGap::new(60.0)) as Box<dyn Controller + Send>)
    })
}

#[test]
fn a_user_law_runs_in_a_platoon_study_at_its_own_equilibrium_gap() {
    let setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    let configs: Vec<_> = ["-PPP", "-PAP", "-APA"]
        .iter()
        .map(|c| c.parse().unwrap())
        .collect();
    let study = run_study_with_laws(&setup, &configs, &laws()).unwrap();
    let builtin = run_study(&setup, &configs).unwrap();
    let law = TimeGap::new(60.0);
    let v0 = setup.cruise_speed();
    // the leader oscillates by ± A around v0: the user law's gap follows s0 + h v
    let amplitude = 10.0 / 3.6;
    for (m, b) in study.configs.iter().zip(&builtin.configs) {
        assert!(!m.collided, "{}", m.config);
        for x in [m.delta_a, m.delta_a_peak, m.delta_d, m.eta] {
            assert!(x.is_finite(), "{}: {m:?}", m.config);
        }
        for (v, vb) in m.vehicles.iter().zip(&b.vehicles) {
            assert!(v.max_abs_acc.is_finite() && v.min_gap.is_finite());
            if v.controller == ControllerKind::Path {
                // started at its own equilibrium s0 + h v0 (31 m), never below the
                // equilibrium at the slowest speed by more than the tracking lag; PATH's
                // own 5 m gap would fail both bounds
                assert!(v.min_gap <= law.gap_at(v0) + 1e-9, "{}: {v:?}", m.config);
                assert!(
                    v.min_gap >= law.gap_at(v0 - amplitude) - 2.0,
                    "{}: {v:?}",
                    m.config
                );
                assert!(vb.min_gap < 10.0, "built-in PATH keeps its 5 m: {vb:?}");
            }
        }
    }
    // the homogeneous baseline of the letter is the user law's platoon
    let star = &study.baselines.homogeneous[&ControllerKind::Path];
    assert!(star.vehicles[1..]
        .iter()
        .all(|v| v.min_gap > law.gap_at(v0 - amplitude) - 2.0));
}

#[test]
fn a_user_law_runs_in_a_sweep_and_its_folder_refuses_the_built_in_laws() {
    let setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    let configs: Vec<Configuration> = ["-PPP", "-PAP"]
        .iter()
        .map(|c| c.parse().unwrap())
        .collect();
    let study = run_study_with_laws(&setup, &configs, &laws()).unwrap();
    let group = SweepGroup::new(setup.clone(), configs.clone());
    let built_in = Sweep::new(vec![group], 1).unwrap();
    let user = built_in.clone().with_laws("time-gap", laws());
    assert_ne!(user.jobs_hash(), built_in.jobs_hash());
    let dir = TempDir::new("user-law", "sweep");
    let outcome = run_sweep(&user, dir.path(), &quiet()).unwrap();
    // the sweep scores every configuration as the study does, on the user law
    assert_eq!(outcome.rows.unwrap(), study.configs);
    // the same folder with the built-in laws is another job list: refused, not mixed
    let err = run_sweep(&built_in, dir.path(), &quiet()).unwrap_err();
    assert!(
        matches!(err, CampaignError::DifferentJobs { .. }),
        "{err:?}"
    );
    // the laws' name is in the manifest, so a merge of the folder checks it
    let merged = TempDir::new("user-law", "merged");
    mixplat::campaign::merge::merge(&[dir.path().to_path_buf()], merged.path()).unwrap();
}

/// One lane (no lane changes), platoons of 4 whose followers and heads run the user law
/// and single ACC vehicles that run it too.
fn ring_setup() -> RingSetup {
    RingSetup {
        length_m: 2000.0,
        lanes: 1,
        density_per_km: 10.0,
        composition: Composition::Platoons {
            n: 4,
            r: 0.6,
            followers: Followers::Path,
        },
        start: Start::Moving,
        warmup_s: 0.0,
        measure_s: 400.0,
        dt_s: 0.05,
        lane_change: LaneChangeSpec::Off,
        ..RingSetup::default()
    }
}

#[test]
fn a_user_law_runs_on_the_ring_and_holds_its_equilibrium_gap() {
    let setup = ring_setup();
    let mut replaced = Vec::new();
    let mut sim = RingSimulation::with_controllers(&setup, |v| {
        replaced.push(v.id);
        // followers a little faster than their head, so they always close up (as the
        // followers' CC set points of the platoon scenarios)
        let follower = v.platoon.is_some_and(|(_, idx)| idx > 0);
        let desired = v.desired_speed + if follower { 5.0 } else { 0.0 };
        Some(Box::new(TimeGap::new(desired)) as Box<dyn Controller + Send>)
    })
    .unwrap();
    let n = sim.vehicle_count();
    assert_eq!(replaced.len(), n, "every vehicle is automated");
    let ids: Vec<VehicleId> = (0..n).map(VehicleId::from_index).collect();
    let start_gaps: Vec<f64> = ids.iter().map(|&i| sim.gap_ahead(i)).collect();
    sim.run_until(f64::INFINITY);
    let law = TimeGap::new(0.0);
    let mut followers = 0;
    for &i in &ids {
        let (v, g) = (sim.speed(i), sim.gap_ahead(i));
        // nobody closer than the law's own gap once the traffic has settled
        assert!(g >= law.gap_at(v) - 0.05, "{i:?}: gap {g} at {v} m/s");
        if sim.kind(i) == mixplat::ring::VehicleKind::Automated(ControllerKind::Path) {
            followers += 1;
            // a platoon follower (started at PATH's 5 m) drives at the speed of the car
            // ahead at the law's equilibrium gap s0 + h v
            let ahead = sim.speed(sim.leader(i).unwrap());
            assert!((v - ahead).abs() < 0.01, "{i:?}: {v} vs {ahead} m/s");
            assert!(
                (g - law.gap_at(v)).abs() < 0.05,
                "{i:?}: gap {g} at {v} m/s"
            );
            assert!((start_gaps[i.index()] - 5.0).abs() < 1e-6);
        }
    }
    assert!(followers >= 6, "{followers} followers");
    let o = sim.finish();
    assert!(o.collision.is_none(), "{:?}", o.collision);
    let q = o.throughput_vph.unwrap();
    assert!(q.is_finite() && q > 0.0);
    assert!(o.mean_speed_kmh.is_some_and(f64::is_finite));
}

#[test]
fn built_in_laws_through_the_ring_s_law_seam_change_nothing() {
    // an ACC vehicle given the built-in ACC law as a user law runs exactly as before
    let setup = RingSetup {
        composition: Composition::Acc,
        lanes: 2,
        density_per_km: 20.0,
        measure_s: 60.0,
        lane_change: LaneChangeSpec::default(),
        ..ring_setup()
    };
    let plain = RingSimulation::new(&setup).unwrap().run();
    let acc = setup.controllers.acc;
    let boxed = RingSimulation::with_controllers(&setup, |v| {
        Some(Box::new(vehicles::Acc {
            params: acc,
            desired_speed: v.desired_speed,
        }) as Box<dyn Controller + Send>)
    })
    .unwrap()
    .run();
    assert_eq!(plain, boxed);
}

/// A user's channel that loses every beacon addressed to one receiver.
struct DeafReceiver(usize);

impl ChannelModel for DeafReceiver {
    fn transmit(&mut self, link: &Link, _beacon: &Beacon, _rng: &mut SimRng) -> Delivery {
        if link.receiver.index() == self.0 {
            Delivery::Dropped
        } else {
            Delivery::Delivered {
                delay: SimDuration::ZERO,
            }
        }
    }
}

#[test]
fn a_user_channel_runs_on_the_ring() {
    let setup = RingSetup {
        measure_s: 20.0,
        ..ring_setup()
    };
    let ideal = RingSimulation::new(&setup).unwrap().run();
    // with the ideal channel every beacon addressed to a member arrives
    assert!(ideal.beacons.sent > 0);
    assert_eq!(ideal.beacons.lost, 0);
    // the second member of the first platoon hears nobody: its addressed beacons are
    // all lost, everybody else's arrive
    let mut sim = RingSimulation::new(&setup).unwrap();
    let deaf = (0..sim.vehicle_count())
        .map(VehicleId::from_index)
        .find(|&v| sim.kind(v) == mixplat::ring::VehicleKind::Automated(ControllerKind::Path))
        .unwrap();
    sim.set_channel(Box::new(DeafReceiver(deaf.index())));
    let o = sim.run();
    assert_eq!(
        o.beacons.sent, ideal.beacons.sent,
        "sending does not depend on the channel"
    );
    assert!(o.beacons.lost > 0);
    assert_eq!(
        o.beacons.received + o.beacons.lost,
        ideal.beacons.received,
        "every addressed beacon is either received or lost"
    );
}
