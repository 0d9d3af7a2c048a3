//! Test fixtures shared by the output modules' tests.

use std::collections::BTreeMap;
use std::fs;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use vehicles::Configuration;

use crate::metrics::{
    Baselines, CommSummary, ConfigMetrics, RunSummary, VehicleMetrics, VehicleSummary,
};
#[cfg(feature = "files")]
use crate::output::ring::RunRow;
use crate::platoon::scenario::ScenarioKind;
use crate::platoon::study::StudyResult;

pub(crate) fn metrics(
    config: &str,
    da: [f64; 2],
    dd: [f64; 2],
    eta: f64,
    collided: bool,
) -> ConfigMetrics {
    let config: Configuration = config.parse().unwrap();
    // a collided configuration: V2 ran into V1, every metric undefined but the gaps
    // (docs/model.md, *Metrics of a collided run*)
    let (da, dd, eta) = if collided {
        ([f64::NAN; 2], [f64::NAN; 2], f64::NAN)
    } else {
        (da, dd, eta)
    };
    let vehicles: Vec<VehicleMetrics> = (1..config.len())
        .map(|i| VehicleMetrics {
            vehicle: i,
            controller: config.kind(i),
            delta_a: da[i - 1],
            delta_a_peak: -da[i - 1],
            delta_d: dd[i - 1],
            max_abs_acc: if collided { f64::NAN } else { 2.5 },
            min_gap: if collided && i == 2 {
                -0.25
            } else {
                10.0 + i as f64
            },
            comm: CommSummary {
                beacons_lost: 3 * i as u64,
                max_age_s: 0.09,
                delta_rms: if config.kind(i) == vehicles::ControllerKind::Gsbl {
                    0.125
                } else {
                    0.0
                },
                delta_max: if config.kind(i) == vehicles::ControllerKind::Gsbl {
                    1.5
                } else {
                    0.0
                },
            },
        })
        .collect();
    ConfigMetrics {
        scenario: ScenarioKind::Braking,
        delta_a: if collided { f64::NAN } else { da[0].min(da[1]) },
        delta_a_vehicle: if da[0] <= da[1] { 1 } else { 2 },
        delta_a_peak: if collided {
            f64::NAN
        } else {
            (-da[0]).min(-da[1])
        },
        delta_a_peak_vehicle: if -da[0] <= -da[1] { 1 } else { 2 },
        delta_d: if collided { f64::NAN } else { dd[0].min(dd[1]) },
        delta_d_vehicle: if dd[0] <= dd[1] { 1 } else { 2 },
        eta,
        collided,
        vehicles,
        config,
    }
}

pub(crate) fn summary(config: &str) -> RunSummary {
    RunSummary {
        scenario: ScenarioKind::Braking,
        config: config.parse().unwrap(),
        vehicles: vec![
            VehicleSummary {
                max_abs_acc: 1.0,
                max_acc: 1.0,
                min_gap: 10.0,
            };
            3
        ],
        max_total_gap: 60.0,
        collision: None,
        end_time_s: 10.0,
        steps: 1000,
        comm: Vec::new(),
    }
}

pub(crate) fn study() -> StudyResult {
    let configs = vec![
        metrics("-PL", [0.5, 1.0], [-1.0, -3.0], 61.0 / 20.0, false),
        metrics("-LP", [-0.25, 0.125], [2.0, 0.0], 1.5, false),
        metrics("-GG", [0.0, 0.75], [-7.5, 1.0], 0.8, true),
    ];
    let acc = summary("-AA");
    StudyResult {
        scenario: ScenarioKind::Braking,
        n: 3,
        configs,
        baselines: Baselines {
            acc: acc.clone(),
            homogeneous: BTreeMap::from([(vehicles::ControllerKind::Acc, acc)]),
        },
        custom_leader: false,
    }
}

/// Distinguishes the tests' folders.
static FOLDERS: AtomicU64 = AtomicU64::new(0);

/// A fresh, empty folder under the system temp dir.
pub(crate) fn temp_folder(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "mixplat-report-{tag}-{}-{}",
        std::process::id(),
        FOLDERS.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = fs::remove_dir_all(&dir);
    dir
}

/// Two ring runs: a clean `acc` run and a collided platoon run.
#[cfg(feature = "files")]
pub(crate) fn run_rows() -> Vec<RunRow> {
    vec![
        RunRow {
            composition: "acc".into(),
            n: None,
            r: None,
            density: 20.0,
            seed: 3,
            throughput_vph: Some(2266.5),
            free_flow_vph: 2301.0,
            collided: false,
            failed: false,
            collision_time_s: None,
            mean_speed_kmh: Some(113.5),
            lane_changes_per_vehicle: Some(2.5),
            lane_changes_per_vehicle_window: Some(1.5),
            lane_changes_by_class: [Some(1.0), Some(3.0), Some(3.5)],
            lane_shares: [Some(0.25), Some(0.5), Some(0.25)],
            most_used_lane_share: Some(0.75),
        },
        RunRow {
            composition: "P".into(),
            n: Some(8),
            r: Some(0.5),
            density: 60.0,
            seed: 1,
            throughput_vph: None,
            free_flow_vph: 6900.0,
            collided: true,
            failed: false,
            collision_time_s: Some(12.5),
            mean_speed_kmh: None,
            // a two-lane ring of two classes, stopped by a collision
            lane_changes_per_vehicle: Some(0.125),
            lane_changes_per_vehicle_window: Some(0.0),
            lane_changes_by_class: [Some(0.25), Some(0.0), None],
            lane_shares: [Some(0.625), Some(0.375), None],
            most_used_lane_share: Some(1.0),
        },
    ]
}
