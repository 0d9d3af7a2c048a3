//! A user-written controller plugged into a platoon without touching the crates.
//!
//! V2 of `-PAP` runs `IntelligentTimeGap`, a radar-only constant-time-gap law with a
//! feed-forward on the predecessor's beaconed acceleration; the rest are built-ins. The
//! example runs the braking scenario and checks that the custom car keeps its
//! equilibrium gap before the manoeuvre and never collides.

use mixplat::{
    ControlInputs, Controller, DataNeeds, EquilibriumGap, PlatoonSetup, PlatoonSimulation,
    ScenarioKind,
};

/// `u = k_g·(g − s₀ − h·v) + k_v·(v_p − v) + u~_{i−1}` (radar gap and speed, predecessor u by beacon).
struct IntelligentTimeGap {
    headway_s: f64,
    standstill_m: f64,
    gap_gain: f64,
    speed_gain: f64,
}

impl Controller for IntelligentTimeGap {
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        let Some(radar) = inputs.radar else {
            return 0.0;
        };
        let v = inputs.ego.speed;
        let feed_forward = inputs.predecessor.map_or(0.0, |b| b.command);
        self.gap_gain * (radar.gap - self.standstill_m - self.headway_s * v)
            + self.speed_gain * (radar.speed - v)
            + feed_forward
    }

    fn data_needs(&self) -> DataNeeds {
        DataNeeds {
            radar: true,
            predecessor_beacon: true,
            ..DataNeeds::default()
        }
    }

    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        EquilibriumGap::Gap(self.standstill_m + self.headway_s * speed)
    }

    fn letter(&self) -> char {
        'X'
    }
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let mut setup = PlatoonSetup::new(ScenarioKind::Braking);
    setup.record_trace = true;
    let mut sim = PlatoonSimulation::new(&setup, &"-PAP".parse()?)?;
    sim.replace_controller(
        2,
        Box::new(IntelligentTimeGap {
            headway_s: 0.8,
            standstill_m: 2.0,
            gap_gain: 0.3,
            speed_gain: 1.0,
        }),
    )?;
    let out = sim.run();
    let trace = out.trace.expect("trace requested");
    let v = setup.cruise_speed();
    let expected = 2.0 + 0.8 * v;
    let start_gap = trace.gaps[0][2];
    anyhow::ensure!(
        (start_gap - expected).abs() < 1e-9,
        "custom car starts at its own equilibrium"
    );
    anyhow::ensure!(out.summary.collision.is_none(), "no collision");
    println!("vehicle  min gap [m]  max |a| [m/s²]");
    for (i, v) in out.summary.vehicles.iter().enumerate().skip(1) {
        println!("V{i:<7} {:>11.3} {:>15.3}", v.min_gap, v.max_abs_acc);
    }
    println!(
        "V2 (custom) started at {start_gap:.2} m = 2 + 0.8 v and stopped without collision; beacons received by V2: {}",
        out.beacons[2].received
    );
    Ok(())
}
