//! Readable fixed-width tables: a study's table, the worst-case line, the ring runs.

use std::fmt::Write as _;

use crate::metrics::{ConfigMetrics, VehicleMetrics};
use crate::output::csv::worst_cases::extreme_by;
use crate::output::ring::RunRow;
use crate::platoon::study::StudyResult;

/// One readable line for a picked row (no line end): its configuration, Δa(c) and its
/// vehicle, Δd(c) and its vehicle, η_c, and a `COLLIDED` marker; fixed widths, three
/// decimals (used by the `worst_cases` example and `mixplat sweep`).
pub fn worst_case_line(m: &ConfigMetrics) -> String {
    format!(
        "{:<17} Δa = {:>8.3} m/s² (V{:<2})  Δd = {:>8.3} m (V{:<2})  η = {:.3}{}",
        m.config.to_string(),
        m.delta_a,
        m.delta_a_vehicle,
        m.delta_d,
        m.delta_d_vehicle,
        m.eta,
        if m.collided { "  COLLIDED" } else { "" }
    )
}

/// A readable fixed-width table of a study: a header line naming the scenario and N, a
/// column header, then one line per configuration with the per-vehicle Δa(c,i) and
/// Δd(c,i) (V1…), Δa(c), Δa⁺(c) and Δd(c) with their argmin vehicle, η and a `COLLIDED`
/// marker; a footer names the worst Δa(c), the worst Δd(c) and the best η. Three decimals.
pub fn format_table(result: &StudyResult) -> String {
    let followers = result.n.saturating_sub(1);
    let config_w = result
        .configs
        .iter()
        .map(|m| m.config.len())
        .max()
        .unwrap_or(0)
        .max(result.n)
        .max("config".len());
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} scenario, N = {}: {} configuration{} (Δa, Δa⁺ in m/s², Δd in m; positive = better)",
        result.scenario,
        result.n,
        result.configs.len(),
        if result.configs.len() == 1 { "" } else { "s" }
    );
    // column header
    let mut header = format!("{:<config_w$}", "config");
    for prefix in ["Δa", "Δd"] {
        header.push_str(" |");
        for i in 1..=followers {
            let _ = write!(header, " {:>8}", format!("{prefix} V{i}"));
        }
    }
    let _ = write!(
        header,
        " | {:>13} {:>13} {:>13} {:>8}",
        "Δa(c)", "Δa⁺(c)", "Δd(c)", "η"
    );
    let _ = writeln!(out, "{}", header.trim_end());
    let _ = writeln!(out, "{}", "-".repeat(header.chars().count()));
    for m in &result.configs {
        let mut line = format!("{:<config_w$}", m.config.to_string());
        let columns: [fn(&VehicleMetrics) -> f64; 2] = [|v| v.delta_a, |v| v.delta_d];
        for value in columns {
            line.push_str(" |");
            for i in 0..followers {
                match m.vehicles.get(i) {
                    Some(v) => {
                        let _ = write!(line, " {:>8.3}", value(v));
                    }
                    None => {
                        let _ = write!(line, " {:>8}", "");
                    }
                }
            }
        }
        let with_vehicle = |x: f64, v: usize| format!("{x:.3} (V{v})");
        let _ = write!(
            line,
            " | {:>13} {:>13} {:>13} {:>8.3}",
            with_vehicle(m.delta_a, m.delta_a_vehicle),
            with_vehicle(m.delta_a_peak, m.delta_a_peak_vehicle),
            with_vehicle(m.delta_d, m.delta_d_vehicle),
            m.eta
        );
        if m.collided {
            line.push_str("  COLLIDED");
        }
        let _ = writeln!(out, "{line}");
    }
    let rows = &result.configs;
    let mut summary = Vec::new();
    if let Some(m) = extreme_by(rows, |m| m.delta_a, true) {
        summary.push(format!("worst Δa(c): {} ({:.3} m/s²)", m.config, m.delta_a));
    }
    if let Some(m) = extreme_by(rows, |m| m.delta_a_peak, true) {
        summary.push(format!(
            "worst Δa⁺(c): {} ({:.3} m/s²)",
            m.config, m.delta_a_peak
        ));
    }
    if let Some(m) = extreme_by(rows, |m| m.delta_d, true) {
        summary.push(format!("worst Δd(c): {} ({:.3} m)", m.config, m.delta_d));
    }
    if let Some(m) = extreme_by(rows, |m| m.eta, false) {
        summary.push(format!("best η: {} ({:.3})", m.config, m.eta));
    }
    for line in summary {
        let _ = writeln!(out, "{line}");
    }
    let collided = rows.iter().filter(|m| m.collided).count();
    if collided > 0 {
        let _ = writeln!(out, "{collided} configuration(s) COLLIDED");
    }
    out
}

/// The rows as the aligned table `mixplat` and the `ring_throughput` example print: one
/// line per run (`q` and `v` empty and `COLLIDED` appended for a collided run), header
/// first.
///
/// ```text
///  comp    n     r      D  seed  q [veh/h]  free flow v [km/h]
///     P    4  0.25     30     1       3360       3413    112.0
/// ```
pub fn format_runs_table(rows: &[RunRow]) -> String {
    let mut out = format!(
        "{:>5} {:>4} {:>5} {:>6} {:>5} {:>10} {:>10} {:>8}\n",
        "comp", "n", "r", "D", "seed", "q [veh/h]", "free flow", "v [km/h]"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:>5} {:>4} {:>5} {:>6} {:>5} {:>10} {:>10.0} {:>8}{}",
            r.composition,
            opt(r.n),
            opt(r.r),
            r.density,
            r.seed,
            opt(r.throughput_vph.map(|x| format!("{x:.0}"))),
            r.free_flow_vph,
            opt(r.mean_speed_kmh.map(|x| format!("{x:.1}"))),
            if r.collided {
                "  COLLIDED"
            } else if r.failed {
                "  FAILED (non-finite law output)"
            } else {
                ""
            }
        );
    }
    out
}

/// An optional value, empty when absent.
fn opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::fixtures::{run_rows, study};

    #[test]
    fn table_lists_configs_and_collisions() {
        let table = format_table(&study());
        assert!(table.starts_with("braking scenario, N = 3"));
        for c in ["-PL", "-LP", "-GG"] {
            assert!(table.contains(c), "{table}");
        }
        let collided: Vec<&str> = table.lines().filter(|l| l.contains("COLLIDED")).collect();
        assert!(collided.iter().any(|l| l.starts_with("-GG")), "{table}");
        assert!(!table
            .lines()
            .any(|l| l.starts_with("-PL") && l.contains("COLLIDED")));
        assert!(table.contains("0.500 (V1)"), "{table}");
        assert!(table.contains("3.050"), "{table}");
        assert!(table.contains("worst Δd(c): -GG"), "{table}");
        assert!(table.contains("best η: -PL"), "{table}");
    }

    #[test]
    fn runs_table_leaves_absent_values_empty() {
        assert_eq!(
            format_runs_table(&run_rows()),
            " comp    n     r      D  seed  q [veh/h]  free flow v [km/h]\n  \
             acc                20     3       2266       2301    113.5\n    \
               P    8   0.5     60     1                  6900           COLLIDED\n"
        );
    }
}
