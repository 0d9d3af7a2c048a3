//! The ring highway (docs/model.md, *Ring road*): lane order, conservation, lane-change safety, ACC free flow
//! and capacity, determinism and resumable campaigns. Tiny rings and short horizons.

use std::fs;

use mixplat::campaign::merge::merge;
use mixplat::campaign::ring::{jobs, run_campaign, RingCampaign};
use mixplat::campaign::sweep::{Shard, SweepOptions};
use mixplat::output::csv::runs;
use mixplat::output::ring::{runs_lines, RunRow};
use mixplat::ring::{
    acc_capacity_vph, Composition, Followers, LaneChangeSpec, MobilParams, RingSetup,
    RingSimulation, Start,
};
use mixplat::sim_core::VehicleId;
use mixplat::SetupError;

use crate::common::{quiet, with_threads, TempDir};

fn small(composition: Composition, density: f64) -> RingSetup {
    RingSetup {
        length_m: 2000.0,
        density_per_km: density,
        composition,
        warmup_s: 20.0,
        measure_s: 40.0,
        dt_s: 0.1,
        ..RingSetup::default()
    }
}

const MIX8: Composition = Composition::Platoons {
    n: 8,
    r: 0.5,
    followers: Followers::Mix,
};

#[test]
fn single_lane_leader_is_the_next_vehicle_ahead_across_the_wrap() {
    let setup = RingSetup {
        lanes: 1,
        length_m: 1000.0,
        density_per_km: 20.0,
        composition: Composition::Acc,
        start: Start::Moving,
        ..small(Composition::Acc, 20.0)
    };
    let mut sim = RingSimulation::new(&setup).unwrap();
    let n = sim.vehicle_count();
    for t in [0.0, 5.0, 17.3, 40.0] {
        sim.run_until(t);
        // independent check: sort by ring position, the leader is the next one, the
        // frontmost one's leader the rearmost
        let mut ids: Vec<VehicleId> = (0..n).map(VehicleId::from_index).collect();
        ids.sort_by(|a, b| sim.position(*a).total_cmp(&sim.position(*b)));
        for k in 0..n {
            let expected = ids[(k + 1) % n];
            assert_eq!(sim.leader(ids[k]), Some(expected), "t = {t}, rank {k}");
            let gap = sim.gap_ahead(ids[k]);
            let raw = (sim.position(expected) - sim.position(ids[k])).rem_euclid(1000.0)
                - sim.length(expected);
            assert!((gap - raw).abs() < 1e-9 && gap > 0.0);
        }
    }
    // vehicles did cross the wrap point
    assert!(sim.time_s() >= 40.0 - 1e-9);
}

/// Each step's displacement of every vehicle, checked against the position update of its
/// kind: human drivers as SUMO's EIDM rings move them (Euler, `dt·v'`), automated vehicles
/// as Plexe's configurations do (ballistic, `dt·(v + v')/2`).
fn displacements_follow(composition: Composition, euler: bool) {
    let setup = RingSetup {
        start: Start::Moving,
        ..small(composition, 40.0)
    };
    let dt = setup.dt_s;
    let mut sim = RingSimulation::new(&setup).unwrap();
    // the step at t = 0, then one step per call
    sim.run_until(0.0);
    let ids: Vec<VehicleId> = (0..sim.vehicle_count())
        .map(VehicleId::from_index)
        .collect();
    let mut moved = 0.0;
    for k in 1..=150 {
        let before: Vec<(f64, f64)> = ids
            .iter()
            .map(|&i| (sim.position(i), sim.speed(i)))
            .collect();
        sim.run_until(k as f64 * dt);
        for (&i, &(x, v)) in ids.iter().zip(&before) {
            let (x1, v1) = (sim.position(i), sim.speed(i));
            let dx = (x1 - x).rem_euclid(setup.length_m);
            let expected = if euler { dt * v1 } else { dt * (v + v1) / 2.0 };
            assert!(
                (dx - expected).abs() < 1e-9,
                "step {k}, {i:?}: moved {dx}, expected {expected}"
            );
            moved += (v1 - v).abs();
        }
    }
    // the speeds did change, so the two updates differ
    assert!(moved > 1.0, "speeds hardly changed ({moved})");
}

#[test]
fn human_drivers_move_as_sumo_s_eidm_does_and_automated_vehicles_ballistically() {
    displacements_follow(Composition::Eidm, true);
    displacements_follow(Composition::Acc, false);
}

/// The lane changes counted so far are the lane switches a step-by-step watcher sees
/// (at most one per vehicle and step), left plus right, and what the outcome reports.
#[test]
fn lane_changes_so_far_are_the_switches_seen_between_steps() {
    let mobil = RingSetup {
        lane_change: LaneChangeSpec::mobil_default(),
        ..small(Composition::Eidm, 30.0)
    };
    // LC2013: two far-apart speed classes, the fast drivers stuck behind slow ones
    let lc2013 = RingSetup {
        speed_classes_kmh: vec![80.0, 130.0],
        warmup_s: 0.0,
        measure_s: 30.0,
        ..small(Composition::Eidm, 60.0)
    };
    for setup in [mobil, lc2013] {
        lane_changes_so_far(&setup);
    }
}

fn lane_changes_so_far(setup: &RingSetup) {
    let mut sim = RingSimulation::new(setup).unwrap();
    let n = sim.vehicle_count();
    let ids: Vec<VehicleId> = (0..n).map(VehicleId::from_index).collect();
    let mut lanes: Vec<usize> = ids.iter().map(|&v| sim.lane(v)).collect();
    let mut seen = vec![0u32; n];
    let mut t = 0.0;
    while !sim.is_finished() {
        t += setup.dt_s;
        sim.run_until(t);
        for (k, &v) in ids.iter().enumerate() {
            let lane = sim.lane(v);
            if lane != lanes[k] {
                seen[k] += 1;
                lanes[k] = lane;
            }
            assert_eq!(sim.lane_changes_of(v), seen[k], "vehicle {k} at t = {t}");
        }
    }
    let stats = sim.lane_change_stats();
    let total: u32 = seen.iter().sum();
    assert!(total > 0, "a dense EIDM ring changes lanes");
    assert_eq!(u64::from(total), stats.left + stats.right);
    let outcome = sim.finish();
    assert_eq!(outcome.lane_changes, stats);
    for (k, record) in outcome.vehicles.iter().enumerate() {
        assert_eq!(record.lane_changes, seen[k]);
    }
}

#[test]
fn vehicle_count_is_conserved_and_every_vehicle_is_in_exactly_one_lane() {
    for composition in [Composition::Eidm, MIX8] {
        let mut sim = RingSimulation::new(&small(composition, 40.0)).unwrap();
        let n = sim.vehicle_count();
        assert_eq!(n, 80);
        for t in [0.0, 10.0, 30.0, 60.0] {
            sim.run_until(t);
            let mut seen = vec![0u32; n];
            for lane in 0..3 {
                for v in sim.lane_order(lane) {
                    seen[v.index()] += 1;
                    assert_eq!(sim.lane(v), lane);
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "{composition} at t = {t}");
        }
        let o = sim.finish();
        assert_eq!(o.vehicles.len(), n);
        assert!(o.collision.is_none(), "{composition}: {:?}", o.collision);
    }
}

#[test]
fn mobil_lane_changes_never_leave_a_gap_below_the_safe_bound() {
    for composition in [Composition::Eidm, Composition::Acc, MIX8] {
        let setup = RingSetup {
            lane_change: LaneChangeSpec::mobil_default(),
            ..small(composition, 30.0)
        };
        let o = RingSimulation::new(&setup).unwrap().run();
        let lc = o.lane_changes;
        let p = MobilParams::default();
        assert!(
            lc.left + lc.right > 0,
            "{composition}: no lane change at all"
        );
        assert!(lc.min_gap_ahead >= p.min_gap_m, "{composition}: {lc:?}");
        assert!(lc.min_gap_behind >= p.min_gap_m, "{composition}: {lc:?}");
        assert!(
            lc.min_follower_accel >= -p.safe_decel,
            "{composition}: {lc:?}"
        );
        assert!(o.collision.is_none());
    }
}

/// Without lane changes every vehicle keeps the lane `i mod 3` it starts in: no change,
/// every vehicle always in its one lane, and with 60 vehicles 20 in each lane.
#[test]
fn without_lane_changes_every_vehicle_keeps_its_starting_lane() {
    let setup = RingSetup {
        lane_change: LaneChangeSpec::Off,
        ..small(Composition::Eidm, 30.0)
    };
    let o = RingSimulation::new(&setup).unwrap().run();
    let lanes = &o.lanes;
    assert_eq!(lanes.vehicles, 60);
    assert_eq!(lanes.changes_per_vehicle, 0.0);
    assert_eq!(lanes.changes_per_vehicle_window, 0.0);
    assert!(lanes.by_class.iter().all(|c| c.changes_per_vehicle == 0.0));
    assert_eq!(lanes.most_used_lane_share, Some(1.0));
    assert_eq!(lanes.lane_shares, vec![1.0 / 3.0; 3]);
    for v in &o.vehicles {
        assert_eq!(v.lane_changes, 0);
        assert_eq!(v.lane, v.id.index() % 3);
    }
}

/// With lane changes: the per-vehicle counts add up to the changes left and right, the window
/// holds no more changes than the whole run, the classes' counts weighted by their sizes
/// give the overall figure, the shares sum to 1 and the most used lane holds at least a
/// third of a vehicle's time. (MOBIL: on this short ring it changes lanes in every
/// composition, where LC2013's ACC traffic may keep its lanes.)
#[test]
fn lane_statistics_add_up() {
    for composition in [Composition::Eidm, Composition::Acc, MIX8] {
        let setup = RingSetup {
            lane_change: LaneChangeSpec::Mobil(Default::default()),
            ..small(composition, 30.0)
        };
        let o = RingSimulation::new(&setup).unwrap().run();
        let lanes = &o.lanes;
        let n = o.vehicles.len() as f64;
        let changes: u64 = o.vehicles.iter().map(|v| u64::from(v.lane_changes)).sum();
        assert!(changes > 0, "{composition}");
        assert_eq!(changes, o.lane_changes.left + o.lane_changes.right);
        assert_eq!(lanes.changes_per_vehicle, changes as f64 / n);
        assert!(lanes.changes_per_vehicle_window <= lanes.changes_per_vehicle);
        let by_class: f64 = lanes
            .by_class
            .iter()
            .map(|c| c.vehicles as f64 * c.changes_per_vehicle)
            .sum();
        assert!((by_class - changes as f64).abs() < 1e-9, "{composition}");
        assert_eq!(
            lanes.by_class.iter().map(|c| c.vehicles).sum::<usize>(),
            o.vehicles.len()
        );
        assert_eq!(lanes.lane_shares.len(), 3);
        let total: f64 = lanes.lane_shares.iter().sum();
        assert!((total - 1.0).abs() < 1e-12, "{composition}: {total}");
        let most = lanes.most_used_lane_share.unwrap();
        assert!((1.0 / 3.0..=1.0).contains(&most), "{composition}: {most}");
        // a vehicle that did not change lane in the window spent it all in one lane
        if lanes.changes_per_vehicle_window == 0.0 {
            assert_eq!(most, 1.0, "{composition}");
        }
    }
}

#[test]
fn all_acc_at_d10_flows_freely() {
    let setup = RingSetup {
        density_per_km: 10.0,
        composition: Composition::Acc,
        warmup_s: 100.0,
        measure_s: 600.0,
        dt_s: 0.1,
        ..RingSetup::default()
    };
    let o = RingSimulation::new(&setup).unwrap().run();
    let q = o.throughput_vph.unwrap();
    let rel = (q - o.free_flow_vph).abs() / o.free_flow_vph;
    assert!(
        rel < 0.03,
        "throughput {q} vs free flow {}",
        o.free_flow_vph
    );
}

#[test]
fn all_acc_never_exceeds_the_acc_capacity_bound() {
    let base = RingSetup {
        length_m: 3000.0,
        composition: Composition::Acc,
        warmup_s: 150.0,
        measure_s: 300.0,
        dt_s: 0.1,
        ..RingSetup::default()
    };
    let v_max = (130.0 + 5.0) / 3.6;
    let acc = base.controllers.acc;
    let capacity = acc_capacity_vph(3, v_max, &acc, 4.0);
    for density in [60.0, 80.0, 120.0] {
        let o = RingSimulation::new(&RingSetup {
            density_per_km: density,
            ..base.clone()
        })
        .unwrap()
        .run();
        let q = o.throughput_vph.unwrap();
        assert!(
            q <= 1.02 * capacity,
            "D = {density}: {q} > capacity {capacity}"
        );
        // tighter: the bound at the measured mean speed (equilibrium spacing at that speed)
        let v = o.mean_speed_kmh.unwrap() / 3.6;
        let at_v = acc_capacity_vph(3, v, &acc, 4.0);
        assert!(
            q <= 1.02 * at_v,
            "D = {density}: {q} > bound {at_v} at {v} m/s"
        );
    }
}

fn row_text(setup: &RingSetup) -> String {
    let o = RingSimulation::new(setup).unwrap().run();
    runs_lines(&[RunRow::new(
        &setup.composition,
        setup.density_per_km,
        setup.seed,
        &o,
    )])
    .unwrap()
}

#[test]
fn same_seed_gives_bit_identical_rows() {
    for composition in [Composition::Eidm, MIX8] {
        let setup = small(composition, 30.0);
        let a = row_text(&setup);
        assert_eq!(a, row_text(&setup));
        let other = RingSetup {
            seed: 2,
            ..setup.clone()
        };
        assert_ne!(a, row_text(&other), "the seed must matter");
    }
}

#[test]
fn bad_setups_name_the_problem() {
    let e = RingSimulation::new(&RingSetup {
        density_per_km: f64::NAN,
        ..RingSetup::default()
    })
    .err()
    .unwrap();
    assert!(e.to_string().contains("density_per_km"), "{e}");
    let e = RingSimulation::new(&RingSetup {
        length_m: 60.0,
        density_per_km: 300.0,
        lanes: 1,
        composition: Composition::Platoons {
            n: 16,
            r: 1.0,
            followers: Followers::Ploeg,
        },
        ..RingSetup::default()
    })
    .err();
    // 18 vehicles, 16 of them a platoon of 16·4 + 15·2 = 94 m > 60 m
    assert!(
        matches!(e, Some(SetupError::PlatoonTooLong { .. })),
        "{e:?}"
    );
}

fn tiny_campaign() -> RingCampaign {
    let base = RingSetup {
        length_m: 1000.0,
        warmup_s: 5.0,
        measure_s: 10.0,
        dt_s: 0.1,
        ..RingSetup::default()
    };
    let comps: Vec<String> = ["eidm", "acc", "P", "G"].map(String::from).to_vec();
    let mut c = RingCampaign::new(
        base,
        jobs(&[20.0, 40.0], &comps, &[4], &[0.5], &[1, 2]).unwrap(),
    );
    c.chunk_size = 3;
    c
}

#[test]
fn campaigns_resume_shard_and_merge_to_the_same_bytes() {
    let campaign = tiny_campaign();
    assert_eq!(campaign.jobs.len(), 16);
    let quiet = quiet();
    let full = TempDir::new("ring", "full");
    let outcome = run_campaign(&campaign, full.path(), &quiet).unwrap();
    assert_eq!(outcome.chunks_computed, 6);
    let reference = fs::read(full.path().join("runs.csv")).unwrap();
    let vol_ref = fs::read(full.path().join("volatility.csv")).unwrap();

    // interrupted after 2 chunks, then resumed
    let resumed = TempDir::new("ring", "resume");
    let first = run_campaign(
        &campaign,
        resumed.path(),
        &SweepOptions {
            max_new_chunks: Some(2),
            ..quiet.clone()
        },
    )
    .unwrap();
    assert!(first.rows.is_none());
    // a torn chunk is recomputed
    let torn = resumed.path().join("chunks/ring-000001-runs.csv");
    fs::write(&torn, "composition,n\nacc,").unwrap();
    let second = run_campaign(&campaign, resumed.path(), &quiet).unwrap();
    assert_eq!((second.chunks_reused, second.chunks_computed), (1, 5));
    assert_eq!(
        fs::read(resumed.path().join("runs.csv")).unwrap(),
        reference
    );

    // two shards into their own folders, then merge
    let (a, b, merged) = (
        TempDir::new("ring", "a"),
        TempDir::new("ring", "b"),
        TempDir::new("ring", "m"),
    );
    for (k, d) in [(1, &a), (2, &b)] {
        let o = run_campaign(
            &campaign,
            d.path(),
            &SweepOptions {
                shard: Some(Shard::new(k, 2).unwrap()),
                ..quiet.clone()
            },
        )
        .unwrap();
        assert_eq!(o.chunks_computed, 3);
    }
    merge(&[a.path().into(), b.path().into()], merged.path()).unwrap();
    assert_eq!(fs::read(merged.path().join("runs.csv")).unwrap(), reference);
    assert_eq!(
        fs::read(merged.path().join("volatility.csv")).unwrap(),
        vol_ref
    );
    assert!(merge(&[a.path().into()], merged.path()).is_err());

    // another job list into the same folder is refused
    let mut other = tiny_campaign();
    other.jobs.truncate(4);
    assert!(run_campaign(&other, full.path(), &quiet).is_err());
}

/// A campaign folder whose chunk was written before the lane statistics (its runs file
/// without their columns) is resumed with that chunk reused, not recomputed: its rows
/// read with empty lane statistics, every other cell as computed now.
#[test]
fn a_chunk_written_before_the_lane_statistics_is_reused() {
    let campaign = tiny_campaign();
    let quiet = quiet();
    let dir = TempDir::new("ring", "old-chunk");
    let fresh = run_campaign(&campaign, dir.path(), &quiet).unwrap();
    let fresh_rows = fresh.rows.unwrap();
    let chunk = dir.path().join("chunks/ring-000000-runs.csv");
    let rows = runs::parse_runs(&fs::read_to_string(&chunk).unwrap()).unwrap();
    let old_header: Vec<&str> = runs::SCHEMA
        .columns
        .iter()
        .filter(|c| !c.may_be_absent())
        .map(|c| c.name)
        .collect();
    assert_eq!(
        old_header.join(","),
        "composition,n,r,density,seed,throughput_vph,free_flow_vph,collided,collision_time_s,mean_speed_kmh"
    );
    let old = runs::SCHEMA
        .write_in_layout_of(&rows, &format!("{}\n", old_header.join(",")))
        .unwrap();
    fs::write(&chunk, &old).unwrap();
    let resumed = run_campaign(&campaign, dir.path(), &quiet).unwrap();
    assert_eq!((resumed.chunks_reused, resumed.chunks_computed), (6, 0));
    let resumed_rows = resumed.rows.unwrap();
    assert_eq!(resumed_rows.len(), fresh_rows.len());
    for (k, (now, before)) in resumed_rows.iter().zip(&fresh_rows).enumerate() {
        if k < campaign.chunk_size {
            assert_eq!(now.lane_changes_per_vehicle, None);
            assert_eq!(now.most_used_lane_share, None);
            assert!(now.lane_shares.iter().all(Option::is_none));
            assert_eq!(
                (now.key(), now.throughput_vph),
                (before.key(), before.throughput_vph)
            );
        } else {
            assert_eq!(now, before);
        }
    }
    // the old chunk is left as it was
    assert_eq!(fs::read_to_string(&chunk).unwrap(), old);
}

#[test]
fn platoons_keep_their_lane_stay_contiguous_and_exchange_beacons() {
    let setup = RingSetup {
        start: Start::Moving,
        ..small(MIX8, 60.0)
    };
    let mut sim = RingSimulation::new(&setup).unwrap();
    // 120 vehicles, round(60 / 8) = 8 platoons of 8 (ids 0..64), platoon k in lane k mod 3
    let lane_of = |k: usize| k % 3;
    for t in [0.0, 20.0, 60.0] {
        sim.run_until(t);
        for k in 0..8 {
            for i in 0..8 {
                let v = VehicleId::from_index(8 * k + i);
                assert_eq!(sim.lane(v), lane_of(k), "t = {t}: platoon {k} member {i}");
                if i > 0 {
                    let ahead = VehicleId::from_index(8 * k + i - 1);
                    assert_eq!(
                        sim.leader(v),
                        Some(ahead),
                        "t = {t}: platoon {k} split at {i}"
                    );
                }
            }
        }
    }
    let o = sim.finish();
    assert!(o.collision.is_none());
    assert!(o.beacons.sent > 0 && o.beacons.received > 0 && o.beacons.lost == 0);
    assert!(o.lane_changes.left + o.lane_changes.right > 0);
}

#[test]
fn campaign_rows_do_not_depend_on_the_thread_count() {
    let campaign = tiny_campaign();
    let quiet = quiet();
    let mut bytes = Vec::new();
    for threads in [1, 3] {
        let dir = TempDir::new("ring", "threads");
        with_threads(threads, || run_campaign(&campaign, dir.path(), &quiet)).unwrap();
        bytes.push(fs::read(dir.path().join("runs.csv")).unwrap());
    }
    assert_eq!(bytes[0], bytes[1]);
}

#[test]
fn lc2013_changes_lanes_on_a_dense_ring_without_collision() {
    // two far-apart speed classes at D = 60: the fast drivers are stuck behind slow ones
    for composition in [Composition::Eidm, Composition::Acc] {
        let setup = RingSetup {
            speed_classes_kmh: vec![80.0, 130.0],
            warmup_s: 0.0,
            measure_s: 60.0,
            ..small(composition, 60.0)
        };
        assert!(setup.lane_change.lc2013().is_some(), "the default model");
        let o = RingSimulation::new(&setup).unwrap().run();
        let lc = o.lane_changes;
        assert!(o.collision.is_none(), "{composition}: {:?}", o.collision);
        assert!(lc.left > 0 && lc.right > 0, "{composition}: {lc:?}");
        assert!(
            lc.min_gap_ahead > 0.0 && lc.min_gap_behind > 0.0,
            "{composition}: {lc:?}"
        );
    }
}
