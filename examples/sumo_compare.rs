//! Side-by-side agreement check with SUMO's own CC model, through the reference SUMO
//! harness `platoon.py` (a libsumo script, not part of this repository).
//!
//! Give it the JSON summary that `platoon.py sweep -n 4 --settle 5 [--comm plexe
//! --beacon-offsets …] --json FILE` wrote; it runs the same configurations in mixplat with
//! the same communication settings, prints a Markdown table of both columns and checks
//! the tolerances of the core issue (perfect: η 0.1 %, Δa 0.01 m/s², Δd 0.01 m, same
//! argmin; plexe: η 0.5 %, Δa 0.05 m/s², Δd 0.05 m). Exits non-zero on a violation.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Parser;
use mixplat::platoon::study::run_study;
use mixplat::{CommMode, PlatoonSetup, ScenarioKind};
use vehicles::Configuration;

#[derive(Parser)]
struct Cli {
    /// SUMO JSON summary from platoon.py (`--json`).
    #[arg(long)]
    sumo_json: PathBuf,
}

fn main() -> std::process::ExitCode {
    mixplat::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let text = std::fs::read_to_string(&cli.sumo_json)
        .with_context(|| format!("reading {}", cli.sumo_json.display()))?;
    let json: serde_json::Value = serde_json::from_str(&text)?;
    let params = &json["params"];
    let plexe = params["beacon_interval"].as_f64().unwrap_or(0.0) > 0.0;
    let offsets: Option<Vec<u32>> = params["beacon_offsets"]
        .as_str()
        .filter(|s| !s.is_empty())
        .map(|s| s.split(',').map(|x| x.trim().parse()).collect())
        .transpose()?;
    let settle = params["settle"].as_f64().context("params.settle")?;
    let election = params["leader_rule"].as_str() != Some("first");
    let (tol_eta, tol_a, tol_d) = if plexe {
        (0.005, 0.05, 0.05)
    } else {
        (0.001, 0.01, 0.01)
    };
    let mut failures = 0;
    println!(
        "comm = {}{}",
        if plexe { "plexe" } else { "perfect" },
        offsets
            .as_ref()
            .map(|o| format!(", beacon offsets {o:?}"))
            .unwrap_or_default()
    );
    for (name, kind) in [
        ("sinusoidal", ScenarioKind::Sinusoidal),
        ("braking", ScenarioKind::Braking),
    ] {
        let Some(metrics) = json["results"][name]["metrics"].as_object() else {
            continue;
        };
        let mut setup = PlatoonSetup::new(kind);
        setup.start_s = settle;
        setup.election = election;
        setup.comm.mode = if plexe {
            CommMode::Plexe
        } else {
            CommMode::Perfect
        };
        setup.comm.offsets = offsets.clone();
        let configs: Vec<Configuration> = metrics
            .keys()
            .map(|c| c.parse())
            .collect::<Result<_, _>>()?;
        let ours = run_study(&setup, &configs)?;
        let ours: BTreeMap<String, _> = ours
            .configs
            .into_iter()
            .map(|m| (m.config.to_string(), m))
            .collect();
        println!("\n### {name}\n");
        println!("| config | η SUMO | η mixplat | Δa SUMO | Δa mixplat | Δa⁺ SUMO | Δa⁺ mixplat | Δd SUMO | Δd mixplat | ok |");
        println!("|---|---|---|---|---|---|---|---|---|---|");
        for (cfg, s) in metrics {
            let m = &ours[cfg];
            let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
            let u = |k: &str| s[k].as_u64().unwrap_or(0) as usize;
            let peak = &s["delta_a_by_metric"]["a_signed"];
            let (s_peak, s_peak_v) = (
                peak[0].as_f64().unwrap_or(f64::NAN),
                peak[1].as_u64().unwrap_or(0) as usize,
            );
            let mut ok = (m.eta / f("eta") - 1.0).abs() <= tol_eta
                && (m.delta_a - f("delta_a")).abs() <= tol_a
                && (m.delta_a_peak - s_peak).abs() <= tol_a
                && (m.delta_d - f("delta_d")).abs() <= tol_d;
            // the argmin must agree unless the two candidates are within tolerance
            let same_vehicle = |ours: usize, theirs: usize, values: &[f64], tol: f64| {
                ours == theirs || (values[ours - 1] - values[theirs - 1]).abs() <= tol
            };
            let da: Vec<f64> = m.vehicles.iter().map(|v| v.delta_a).collect();
            let dd: Vec<f64> = m.vehicles.iter().map(|v| v.delta_d).collect();
            if !plexe {
                ok &= same_vehicle(m.delta_a_vehicle, u("delta_a_veh"), &da, 1e-9)
                    && same_vehicle(m.delta_d_vehicle, u("delta_d_veh"), &dd, 1e-9);
            }
            if !ok {
                failures += 1;
            }
            println!(
                "| `{cfg}` | {:.4} | {:.4} | {:.4} (V{}) | {:.4} (V{}) | {:.4} (V{}) | {:.4} (V{}) | {:.4} (V{}) | {:.4} (V{}) | {} |",
                f("eta"),
                m.eta,
                f("delta_a"),
                u("delta_a_veh"),
                m.delta_a,
                m.delta_a_vehicle,
                s_peak,
                s_peak_v,
                m.delta_a_peak,
                m.delta_a_peak_vehicle,
                f("delta_d"),
                u("delta_d_veh"),
                m.delta_d,
                m.delta_d_vehicle,
                if ok { "yes" } else { "**NO**" }
            );
        }
    }
    if failures > 0 {
        bail!("{failures} configuration(s) outside tolerance");
    }
    println!("\nall within tolerance (η {tol_eta}, Δa {tol_a} m/s², Δd {tol_d} m)");
    Ok(())
}
