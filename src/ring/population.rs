//! Who is on the ring and where they start (docs/model.md, *Ring road*).
//!
//! - **Count**: `round(D·L/1000)` vehicles.
//! - **Desired speeds**: class `k mod 3` (100, 115, 130 km/h by default) plus a uniform
//!   spread of ±5 km/h, drawn from the substream `("desired-speed", vehicle)`; a platoon
//!   shares one desired speed, drawn from `("platoon-speed", platoon)`.
//! - **all-EIDM, all-ACC**: exactly the SUMO harness (`ring.py`): vehicle i at
//!   `i·L/n` along the ring, lane `i mod M`, class `i mod 3`.
//! - **platoons**: `round(R·n/N)` platoons of N (V0 ACC, followers P / L / G, or each
//!   follower drawn from {P, L, G} on `("platoon-mix", platoon)`); platoon k has class
//!   `k mod 3` and drives in lane `min(class, M − 1)` (100 → lane 0). The other vehicles
//!   are single ACC vehicles, classes round-robin, each put in the lane that holds the
//!   fewest vehicles so far (lowest lane on ties). In each lane the units (platoon blocks
//!   at their equilibrium gaps, single vehicles) are interleaved evenly and the free space
//!   is shared equally in front of every unit.
//! - Speeds: 0 for [`Start::Rest`]; for [`Start::Moving`] one speed per lane (see there),
//!   platoon gaps at that speed.

use sim_core::rand::RngExt as _;
use sim_core::{FieldError, RngStreams};
use vehicles::{BuiltinController, Configuration, Controller as _, ControllerKind, EquilibriumGap};

use super::{Composition, Followers, RingSetup, Start, VehicleKind, KMH};
use crate::error::SetupError;

/// One vehicle's initial state and identity.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialVehicle {
    /// Its law.
    pub kind: VehicleKind,
    /// Lane (0 rightmost).
    pub lane: usize,
    /// Front-bumper coordinate along the ring \[m\], unwrapped (the ring position is this
    /// modulo L); members of one platoon are contiguous in it.
    pub odometer: f64,
    /// Initial speed [m/s].
    pub speed: f64,
    /// Desired speed [m/s].
    pub desired_speed: f64,
    /// Desired-speed class: index into [`RingSetup::speed_classes_kmh`] (0 = the first,
    /// 100 km/h by default).
    pub class: usize,
    /// Length \[m\].
    pub length: f64,
    /// (platoon, index in it) for platoon members.
    pub platoon: Option<(usize, usize)>,
}

/// The whole population of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Population {
    /// Every vehicle; platoon members first (V0 … V(N−1) of each platoon), then singles.
    pub vehicles: Vec<InitialVehicle>,
    /// Each platoon's configuration (`A` head, then the followers' letters) and members.
    pub platoons: Vec<(Configuration, Vec<usize>)>,
}

/// A block placed in a lane: vehicle indices front first and their gaps (gap of member
/// k to member k−1; entry 0 unused).
struct Unit {
    members: Vec<usize>,
    key: f64,
}

/// The class of the k-th vehicle (or platoon) of a round-robin assignment.
fn round_robin_class(setup: &RingSetup, k: usize) -> usize {
    k % setup.speed_classes_kmh.len()
}

/// A desired speed of class `class` (an index into the classes) with its spread.
fn class_speed(setup: &RingSetup, class: usize, rng: &mut sim_core::SimRng) -> f64 {
    let base = setup.speed_classes_kmh[class];
    let spread = setup.speed_spread_kmh;
    let delta = if spread > 0.0 {
        rng.random_range(-spread..spread)
    } else {
        0.0
    };
    (base + delta) * KMH
}

/// Builds the population of `setup` (validated by the caller).
pub fn build(setup: &RingSetup) -> Result<Population, SetupError> {
    let n_total = setup.vehicle_count();
    let streams = RngStreams::new(setup.seed);
    let lanes = setup.lanes;
    let l = setup.length_m;
    let eidm_len = setup.eidm.length;
    let acc_len = setup.automated_length_m;
    match setup.composition {
        Composition::Eidm | Composition::Acc => {
            let (kind, len) = if setup.composition == Composition::Eidm {
                (VehicleKind::Human, eidm_len)
            } else {
                (VehicleKind::Automated(ControllerKind::Acc), acc_len)
            };
            let spacing = l / n_total as f64;
            let per_lane = n_total.div_ceil(lanes);
            let lane_spacing = spacing * lanes.min(n_total) as f64;
            if lane_spacing <= len {
                return Err(SetupError::TooDense {
                    lane: 0,
                    vehicles: per_lane,
                    needed_m: per_lane as f64 * len,
                    length_m: l,
                });
            }
            let mut vehicles: Vec<InitialVehicle> = (0..n_total)
                .map(|i| {
                    let mut rng = streams.substream("desired-speed", i as u64);
                    let class = round_robin_class(setup, i);
                    InitialVehicle {
                        kind,
                        lane: i % lanes,
                        odometer: i as f64 * spacing,
                        speed: 0.0,
                        desired_speed: class_speed(setup, class, &mut rng),
                        class,
                        length: len,
                        platoon: None,
                    }
                })
                .collect();
            if setup.start == Start::Moving {
                let gap = lane_spacing - len;
                for lane in 0..lanes {
                    let slowest = vehicles
                        .iter()
                        .filter(|v| v.lane == lane)
                        .map(|v| v.desired_speed)
                        .fold(f64::INFINITY, f64::min);
                    let v_eq = match kind {
                        // EIDM equilibrium bumper gap 0.25 + s0 + 0.05 + vT
                        VehicleKind::Human => (gap - setup.eidm.min_gap - 0.3) / setup.eidm.tau_s,
                        _ => {
                            let acc = &setup.controllers.acc;
                            (gap - acc.standstill_m) / acc.headway_s
                        }
                    };
                    let v = v_eq.min(slowest).max(0.0);
                    for veh in vehicles.iter_mut().filter(|v| v.lane == lane) {
                        veh.speed = v;
                    }
                }
            }
            Ok(Population {
                vehicles,
                platoons: Vec::new(),
            })
        }
        Composition::Platoons { n, r, followers } => {
            build_with_platoons(setup, &streams, n_total, n, r, followers)
        }
    }
}

fn build_with_platoons(
    setup: &RingSetup,
    streams: &RngStreams,
    n_total: usize,
    n: usize,
    r: f64,
    followers: Followers,
) -> Result<Population, SetupError> {
    let lanes = setup.lanes;
    let l = setup.length_m;
    let acc_len = setup.automated_length_m;
    let n_platoons = (((r * n_total as f64) / n as f64).round() as usize).min(n_total / n);
    let mut vehicles = Vec::with_capacity(n_total);
    let mut platoons = Vec::with_capacity(n_platoons);
    let mut lane_units: Vec<Vec<Unit>> = (0..lanes).map(|_| Vec::new()).collect();
    let mut lane_counts = vec![0usize; lanes];
    for k in 0..n_platoons {
        let class = round_robin_class(setup, k);
        let lane = class.min(lanes - 1);
        let desired = class_speed(
            setup,
            class,
            &mut streams.substream("platoon-speed", k as u64),
        );
        let mut mix = streams.substream("platoon-mix", k as u64);
        let mut kinds = vec![ControllerKind::Acc];
        for _ in 1..n {
            kinds.push(match followers.kind() {
                Some(kind) => kind,
                None => Followers::MIX[mix.random_range(0..Followers::MIX.len())],
            });
        }
        let config = Configuration::from_kinds(kinds)
            .map_err(|e| FieldError::new("composition", e, "a valid platoon"))?;
        let first = vehicles.len();
        let members: Vec<usize> = (first..first + n).collect();
        for (i, &kind) in config.kinds().iter().enumerate() {
            vehicles.push(InitialVehicle {
                kind: VehicleKind::Automated(kind),
                lane,
                odometer: 0.0,
                speed: 0.0,
                desired_speed: desired,
                class,
                length: acc_len,
                platoon: Some((k, i)),
            });
        }
        lane_counts[lane] += n;
        lane_units[lane].push(Unit {
            members: members.clone(),
            key: 0.0,
        });
        platoons.push((config, members));
    }
    let singles = n_total - n_platoons * n;
    for s in 0..singles {
        let lane = (0..lanes).min_by_key(|&q| (lane_counts[q], q)).unwrap_or(0);
        lane_counts[lane] += 1;
        let index = vehicles.len();
        let mut rng = streams.substream("desired-speed", index as u64);
        let class = round_robin_class(setup, s);
        vehicles.push(InitialVehicle {
            kind: VehicleKind::Automated(ControllerKind::Acc),
            lane,
            odometer: 0.0,
            speed: 0.0,
            desired_speed: class_speed(setup, class, &mut rng),
            class,
            length: acc_len,
            platoon: None,
        });
        lane_units[lane].push(Unit {
            members: vec![index],
            key: 0.0,
        });
    }
    // one controller per platoon member, for the equilibrium gaps
    let mut gap_models: Vec<Option<BuiltinController>> = vec![None; vehicles.len()];
    for (config, members) in &platoons {
        let roles = config.roles(setup.election);
        for (i, &m) in members.iter().enumerate() {
            gap_models[m] = Some(BuiltinController::for_kind(
                config.kind(i),
                roles[i],
                &setup.controllers,
                vehicles[m].desired_speed,
            ));
        }
        let needed = block_length(&vehicles, &gap_models, members, 0.0);
        if needed > l {
            return Err(SetupError::PlatoonTooLong {
                n: members.len(),
                needed_m: needed,
                length_m: l,
            });
        }
    }
    let acc = setup.controllers.acc;
    for (lane, units) in lane_units.iter_mut().enumerate() {
        if units.is_empty() {
            continue;
        }
        // interleave: platoons at (j + ½)/P, singles at (j + ½)/S
        let n_blocks = units.iter().filter(|u| u.members.len() > 1).count().max(1);
        let n_singles = units.iter().filter(|u| u.members.len() == 1).count().max(1);
        let (mut jb, mut js) = (0usize, 0usize);
        for u in units.iter_mut() {
            u.key = if u.members.len() > 1 {
                jb += 1;
                (jb as f64 - 0.5) / n_blocks as f64
            } else {
                js += 1;
                (js as f64 - 0.5) / n_singles as f64
            };
        }
        units.sort_by(|a, b| {
            a.key
                .total_cmp(&b.key)
                .then(a.members[0].cmp(&b.members[0]))
        });
        let count = units.len() as f64;
        let occupied = |v: f64| -> f64 {
            units
                .iter()
                .map(|u| block_length(&vehicles, &gap_models, &u.members, v))
                .sum()
        };
        let free0 = (l - occupied(0.0)) / count;
        let vehicles_in_lane = units.iter().map(|u| u.members.len()).sum();
        if free0 <= 0.0 {
            return Err(SetupError::TooDense {
                lane,
                vehicles: vehicles_in_lane,
                needed_m: occupied(0.0),
                length_m: l,
            });
        }
        let speed = match setup.start {
            Start::Rest => 0.0,
            Start::Moving => {
                let slowest = units
                    .iter()
                    .flat_map(|u| u.members.iter())
                    .map(|&m| vehicles[m].desired_speed)
                    .fold(f64::INFINITY, f64::min);
                let fits =
                    |v: f64| (l - occupied(v)) / count >= acc.standstill_m + acc.headway_s * v;
                if fits(slowest) {
                    slowest
                } else if !fits(0.0) {
                    0.0
                } else {
                    let (mut lo, mut hi) = (0.0, slowest);
                    for _ in 0..60 {
                        let mid = 0.5 * (lo + hi);
                        if fits(mid) {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    lo
                }
            }
        };
        let free = (l - occupied(speed)) / count;
        // lay the units out from a lane-dependent origin, rear first within each block
        let mut cursor = lane as f64 * l / (vehicles.len() as f64).max(1.0);
        for u in units.iter() {
            cursor += free;
            let gaps = block_gaps(&vehicles, &gap_models, &u.members, speed);
            // rear vehicle's rear bumper at cursor
            let mut front = cursor;
            for (k, &m) in u.members.iter().enumerate().rev() {
                front += vehicles[m].length;
                vehicles[m].odometer = front;
                vehicles[m].speed = speed;
                if k > 0 {
                    front += gaps[k];
                }
            }
            cursor = front;
        }
    }
    Ok(Population { vehicles, platoons })
}

/// Gaps inside a block at speed `v` (entry k: member k to member k − 1), GSBL solved from
/// the rear (a GSBL car with a follower keeps its follower's gap).
fn block_gaps(
    vehicles: &[InitialVehicle],
    models: &[Option<BuiltinController>],
    members: &[usize],
    v: f64,
) -> Vec<f64> {
    let n = members.len();
    let mut gaps = vec![0.0; n];
    let _ = vehicles;
    for k in (1..n).rev() {
        let Some(model) = &models[members[k]] else {
            continue;
        };
        gaps[k] = match model.equilibrium_gap(v) {
            EquilibriumGap::Gap(g) => g,
            EquilibriumGap::SameAsFollower { alone } => {
                if k + 1 < n {
                    gaps[k + 1]
                } else {
                    alone
                }
            }
        };
    }
    gaps
}

/// Length of a block (vehicle lengths plus inner gaps) at speed `v` \[m\].
fn block_length(
    vehicles: &[InitialVehicle],
    models: &[Option<BuiltinController>],
    members: &[usize],
    v: f64,
) -> f64 {
    let gaps: f64 = block_gaps(vehicles, models, members, v).iter().sum();
    gaps + members.iter().map(|&m| vehicles[m].length).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn platoon_population_counts_and_lanes() {
        let setup = RingSetup {
            density_per_km: 60.0,
            composition: Composition::Platoons {
                n: 8,
                r: 0.5,
                followers: Followers::Mix,
            },
            ..RingSetup::default()
        };
        let p = build(&setup).unwrap();
        assert_eq!(p.vehicles.len(), 600);
        assert_eq!(p.platoons.len(), 38); // round(300 / 8)
        for (k, (config, members)) in p.platoons.iter().enumerate() {
            assert_eq!(config.kind(0), ControllerKind::Acc);
            let lane = p.vehicles[members[0]].lane;
            assert_eq!(lane, k % 3);
            for w in members.windows(2) {
                let (a, b) = (&p.vehicles[w[0]], &p.vehicles[w[1]]);
                assert_eq!(b.lane, lane);
                assert!(a.odometer - a.length - b.odometer >= 1.99);
            }
        }
    }

    /// Every vehicle's desired speed lies within the spread of the class it records, and
    /// the classes are equally frequent in an all-EIDM ring.
    #[test]
    fn each_vehicle_records_the_class_of_its_desired_speed() {
        for composition in [
            Composition::Eidm,
            Composition::Platoons {
                n: 4,
                r: 0.5,
                followers: Followers::Mix,
            },
        ] {
            let setup = RingSetup {
                density_per_km: 30.0,
                composition,
                ..RingSetup::default()
            };
            let p = build(&setup).unwrap();
            let mut per_class = vec![0usize; setup.speed_classes_kmh.len()];
            for v in &p.vehicles {
                let base = setup.speed_classes_kmh[v.class] * KMH;
                let spread = setup.speed_spread_kmh * KMH;
                assert!((v.desired_speed - base).abs() <= spread + 1e-12, "{v:?}");
                per_class[v.class] += 1;
            }
            if composition == Composition::Eidm {
                assert_eq!(per_class, vec![100; 3]);
            }
        }
    }

    #[test]
    fn too_long_platoon_is_an_error() {
        let setup = RingSetup {
            length_m: 50.0,
            density_per_km: 200.0, // 10 vehicles
            composition: Composition::Platoons {
                n: 10,
                r: 1.0,
                followers: Followers::Path,
            },
            ..RingSetup::default()
        };
        assert!(matches!(
            build(&setup),
            Err(SetupError::PlatoonTooLong { .. })
        ));
    }
}
