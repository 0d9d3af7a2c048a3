//! How files and the ring campaign's manifest spell a [`RingSetup`]: every field under its
//! own name, except the lane-change model, which is up to three tables (`lane_change`,
//! `lc2013`, `mobil`; see [`LaneChangeTables`]). MOBIL set-ups serialise exactly as they
//! did before LC2013 existed (the `mobil` table in the same place), so an earlier
//! campaign's manifest hash is unchanged and its folder resumes.

use net_models::ChannelSpec;
use serde::{Deserialize, Serialize};
use vehicles::{ControllerParams, EidmParams, PowertrainParams};

use super::lane_change::lc2013::Lc2013Params;
use super::lane_change::{LaneChangeSpec, LaneChangeTables, MobilTable, ModelChoice};
use super::{Composition, RingSetup, Start};

/// [`RingSetup`] as serde sees it (same field order; the lane-change tables where the
/// `mobil` table always was).
#[derive(Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub(super) struct RingSetupFields {
    length_m: f64,
    lanes: usize,
    density_per_km: f64,
    composition: Composition,
    seed: u64,
    start: Start,
    speed_classes_kmh: Vec<f64>,
    speed_spread_kmh: f64,
    warmup_s: f64,
    measure_s: f64,
    dt_s: f64,
    radar_range_m: f64,
    beacon_interval_s: f64,
    sample_period_s: f64,
    detector_interval_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    lane_change: Option<ModelChoice>,
    #[serde(skip_serializing_if = "Option::is_none")]
    lc2013: Option<Lc2013Params>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mobil: Option<MobilTable>,
    eidm: EidmParams,
    controllers: ControllerParams,
    powertrain: PowertrainParams,
    automated_length_m: f64,
    election: bool,
    channel: ChannelSpec,
}

impl Default for RingSetupFields {
    /// [`RingSetup::default`] with no lane-change table given (LC2013 with its defaults).
    fn default() -> Self {
        Self {
            lane_change: None,
            lc2013: None,
            mobil: None,
            ..RingSetup::default().into()
        }
    }
}

impl From<RingSetup> for RingSetupFields {
    fn from(s: RingSetup) -> Self {
        let LaneChangeTables {
            lane_change,
            lc2013,
            mobil,
        } = s.lane_change.into();
        Self {
            length_m: s.length_m,
            lanes: s.lanes,
            density_per_km: s.density_per_km,
            composition: s.composition,
            seed: s.seed,
            start: s.start,
            speed_classes_kmh: s.speed_classes_kmh,
            speed_spread_kmh: s.speed_spread_kmh,
            warmup_s: s.warmup_s,
            measure_s: s.measure_s,
            dt_s: s.dt_s,
            radar_range_m: s.radar_range_m,
            beacon_interval_s: s.beacon_interval_s,
            sample_period_s: s.sample_period_s,
            detector_interval_s: s.detector_interval_s,
            lane_change,
            lc2013,
            mobil,
            eidm: s.eidm,
            controllers: s.controllers,
            powertrain: s.powertrain,
            automated_length_m: s.automated_length_m,
            election: s.election,
            channel: s.channel,
        }
    }
}

impl TryFrom<RingSetupFields> for RingSetup {
    type Error = String;

    fn try_from(f: RingSetupFields) -> Result<Self, String> {
        let lane_change = LaneChangeSpec::try_from(LaneChangeTables {
            lane_change: f.lane_change,
            lc2013: f.lc2013,
            mobil: f.mobil,
        })?;
        Ok(Self {
            length_m: f.length_m,
            lanes: f.lanes,
            density_per_km: f.density_per_km,
            composition: f.composition,
            seed: f.seed,
            start: f.start,
            speed_classes_kmh: f.speed_classes_kmh,
            speed_spread_kmh: f.speed_spread_kmh,
            warmup_s: f.warmup_s,
            measure_s: f.measure_s,
            dt_s: f.dt_s,
            radar_range_m: f.radar_range_m,
            beacon_interval_s: f.beacon_interval_s,
            sample_period_s: f.sample_period_s,
            detector_interval_s: f.detector_interval_s,
            lane_change,
            eidm: f.eidm,
            controllers: f.controllers,
            powertrain: f.powertrain,
            automated_length_m: f.automated_length_m,
            election: f.election,
            channel: f.channel,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ring::MobilParams;

    #[test]
    fn mobil_set_ups_keep_their_manifest_form_and_lc2013_round_trips() {
        // the form every existing file and ring campaign manifest (its hash) spells
        let mobil = RingSetup {
            lane_change: LaneChangeSpec::Mobil(MobilParams::default()),
            ..RingSetup::default()
        };
        let json = serde_json::to_string(&mobil).unwrap();
        assert!(json.contains(
            r#""detector_interval_s":15.0,"mobil":{"politeness":0.5,"threshold":0.1,"keep_right_bias":0.3,"safe_decel":4.0,"min_gap_m":2.0,"closing_time_s":1.0,"period_s":0.5,"enabled":true,"no_passing_right":true},"eidm":"#
        ), "{json}");
        assert!(!json.contains("lane_change") && !json.contains("lc2013"));
        let back: RingSetup = serde_json::from_str(&json).unwrap();
        assert_eq!(back, mobil);
        for spec in [LaneChangeSpec::Off, LaneChangeSpec::default()] {
            let s = RingSetup {
                lane_change: spec,
                ..RingSetup::default()
            };
            let back: RingSetup =
                serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
            assert_eq!(back, s);
        }
        let lc = serde_json::to_string(&RingSetup::default()).unwrap();
        assert!(
            lc.contains(
                r#""lane_change":{"model":"lc2013"},"lc2013":{"speed_gain_threshold":0.2,"#
            ),
            "{lc}"
        );
    }

    #[test]
    fn the_tables_pick_the_model() {
        let parse = |json: &str| serde_json::from_str::<RingSetup>(json).map(|s| s.lane_change);
        assert_eq!(parse("{}").unwrap(), LaneChangeSpec::default());
        assert_eq!(
            parse(r#"{"mobil":{"enabled":false}}"#).unwrap(),
            LaneChangeSpec::Off
        );
        let p = parse(r#"{"mobil":{"politeness":0.25}}"#).unwrap();
        assert_eq!(p.mobil().map(|p| p.politeness), Some(0.25));
        let p = parse(r#"{"lane_change":{"model":"mobil"}}"#).unwrap();
        assert_eq!(p, LaneChangeSpec::Mobil(MobilParams::default()));
        let p = parse(r#"{"lc2013":{"period_s":0.5}}"#).unwrap();
        assert_eq!(p.lc2013().map(|p| p.period_s), Some(0.5));
        assert_eq!(
            parse(r#"{"lane_change":{"model":"off"}}"#).unwrap(),
            LaneChangeSpec::Off
        );
        for bad in [
            r#"{"lane_change":{"model":"lc2013"},"mobil":{}}"#,
            r#"{"lane_change":{"model":"mobil"},"lc2013":{}}"#,
            r#"{"lane_change":{"model":"krauss"}}"#,
            r#"{"lc2013":{},"mobil":{}}"#,
            r#"{"lc2013":{"speed_gain":0.1}}"#,
            r#"{"mobil":{"politness":0.25}}"#,
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
