//! Readable fixed-width tables: a study's table, the worst-case line, the ring runs.

use std::fmt::Write as _;

use crate::metrics::{ConfigMetrics, VehicleMetrics};
use crate::output::csv::worst_cases::{extreme_by, SeedSpread};
use crate::output::ring::RunRow;
use crate::platoon::study::StudyResult;

/// One readable line for a picked row (no line end): its configuration, Δa(c) and its
/// vehicle, Δd(c) and its vehicle, η_c, and a `COLLIDED` marker; fixed widths, three
/// decimals (used by the `worst_cases` example and `mixplat sweep`).
pub fn worst_case_line(m: &ConfigMetrics) -> String {
    format!(
        "{:<17} Δa = {:>8} m/s² (V{:<2})  Δd = {:>8} m (V{:<2})  η = {}{}",
        m.config.to_string(),
        metric(m.delta_a),
        m.delta_a_vehicle,
        metric(m.delta_d),
        m.delta_d_vehicle,
        metric(m.eta),
        if m.collided { "  COLLIDED" } else { "" }
    )
}

/// One readable line for a configuration picked over several seeds (no line end): its
/// configuration, then min/median/max of Δa(c), Δd(c) and η_c over the seeds, and a
/// `COLLIDED` marker with the number of seeds it collided under; three decimals.
pub fn seed_spread_line(s: &SeedSpread) -> String {
    let spread = |v: &[f64; 3]| format!("{}/{}/{}", metric(v[0]), metric(v[1]), metric(v[2]));
    format!(
        "{:<17} Δa = {} m/s²  Δd = {} m  η = {}  (min/median/max over {}){}",
        s.config.to_string(),
        spread(&s.delta_a),
        spread(&s.delta_d),
        spread(&s.eta),
        plural(s.seeds, "seed"),
        if s.collided() {
            format!("  COLLIDED under {} of them", s.collided_seeds)
        } else {
            String::new()
        }
    )
}

/// `n` and the noun, plural unless `n` is 1: `1 chunk`, `4 chunks`, `0 threads`.
///
/// ```
/// use mixplat::output::plural;
/// assert_eq!(plural(1, "chunk"), "1 chunk");
/// assert_eq!(plural(2, "thread"), "2 threads");
/// ```
pub fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// A metric with three decimals, `n/a` when undefined (NaN: a collided configuration or
/// baseline, docs/model.md, *Metrics of a collided run*).
fn metric(value: f64) -> String {
    if value.is_nan() {
        "n/a".to_owned()
    } else {
        format!("{value:.3}")
    }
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
                        let _ = write!(line, " {:>8}", metric(value(v)));
                    }
                    None => {
                        let _ = write!(line, " {:>8}", "");
                    }
                }
            }
        }
        let with_vehicle = |x: f64, v: usize| format!("{} (V{v})", metric(x));
        let _ = write!(
            line,
            " | {:>13} {:>13} {:>13} {:>8}",
            with_vehicle(m.delta_a, m.delta_a_vehicle),
            with_vehicle(m.delta_a_peak, m.delta_a_peak_vehicle),
            with_vehicle(m.delta_d, m.delta_d_vehicle),
            metric(m.eta)
        );
        if m.collided {
            line.push_str("  COLLIDED");
        }
        let _ = writeln!(out, "{line}");
    }
    let rows = &result.configs;
    let mut summary = Vec::new();
    let worst = |m: &ConfigMetrics, value: f64, unit: &str| {
        if m.collided {
            format!("{} (COLLIDED)", m.config)
        } else {
            format!("{} ({}{unit})", m.config, metric(value))
        }
    };
    if let Some(m) = extreme_by(rows, |m| m.delta_a, true) {
        summary.push(format!("worst Δa(c): {}", worst(m, m.delta_a, " m/s²")));
    }
    if let Some(m) = extreme_by(rows, |m| m.delta_a_peak, true) {
        summary.push(format!(
            "worst Δa⁺(c): {}",
            worst(m, m.delta_a_peak, " m/s²")
        ));
    }
    if let Some(m) = extreme_by(rows, |m| m.delta_d, true) {
        summary.push(format!("worst Δd(c): {}", worst(m, m.delta_d, " m")));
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
/// first, with the run's lane statistics (`docs/model.md`, *Lane statistics*): lane
/// changes per vehicle over the whole run, the same per desired-speed class (100, 115,
/// 130 km/h by default), the lane shares right → left and the mean most-used-lane share (empty for a
/// row read from a file written before them).
///
/// ```text
///  comp    n     r      D  seed  q [veh/h]  free flow v [km/h]  LC/veh   LC/veh by class  lanes right→left  most used
///  eidm                60     1       6249       6895    104.6   11.03  6.50/13.42/13.19    0.38/0.34/0.28       0.73
/// ```
pub fn format_runs_table(rows: &[RunRow]) -> String {
    let mut out = format!(
        "{:>5} {:>4} {:>5} {:>6} {:>5} {:>10} {:>10} {:>8} {:>7} {:>17} {:>17} {:>10}\n",
        "comp",
        "n",
        "r",
        "D",
        "seed",
        "q [veh/h]",
        "free flow",
        "v [km/h]",
        "LC/veh",
        "LC/veh by class",
        "lanes right→left",
        "most used"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:>5} {:>4} {:>5} {:>6} {:>5} {:>10} {:>10.0} {:>8} {:>7} {:>17} {:>17} {:>10}{}",
            r.composition,
            opt(r.n),
            opt(r.r),
            r.density,
            r.seed,
            opt(r.throughput_vph.map(|x| format!("{x:.0}"))),
            r.free_flow_vph,
            opt(r.mean_speed_kmh.map(|x| format!("{x:.1}"))),
            opt(r.lane_changes_per_vehicle.map(|x| format!("{x:.2}"))),
            slashed(&r.lane_changes_by_class),
            slashed(&r.lane_shares),
            opt(r.most_used_lane_share.map(|x| format!("{x:.2}"))),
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

/// The present values joined by `/`, two decimals (`1.00/3.00/3.50`; empty if none).
pub fn slashed(values: &[Option<f64>]) -> String {
    values
        .iter()
        .flatten()
        .map(|x| format!("{x:.2}"))
        .collect::<Vec<_>>()
        .join("/")
}

/// The lane statistics of runs grouped by experiment (composition, N, R, D, in the order
/// they first appear), each the mean over the group's runs that have them (`runs`):
/// lane changes per vehicle over the whole run and in the window, per desired-speed class
/// (in the order of the classes, 100, 115, 130 km/h by default), the lane shares right →
/// left and the most-used-lane share; a group whose runs have none (read from a file
/// written before them) shows empty cells. Printed by the `ring_volatility` example.
///
/// ```text
///  comp    n     r      D  runs  LC/veh  window  LC/veh by class  lanes right→left  most used
///  eidm                60     1   11.03    6.26  6.50/13.42/13.19    0.38/0.34/0.28       0.73
/// ```
pub fn format_lane_table(rows: &[RunRow]) -> String {
    let mut out = format!(
        "{:>5} {:>4} {:>5} {:>6} {:>5} {:>7} {:>7} {:>17} {:>17} {:>10}\n",
        "comp",
        "n",
        "r",
        "D",
        "runs",
        "LC/veh",
        "window",
        "LC/veh by class",
        "lanes right→left",
        "most used"
    );
    let key = |r: &RunRow| {
        (
            r.composition.clone(),
            r.n,
            r.r.map(f64::to_bits),
            r.density.to_bits(),
        )
    };
    let mut keys = Vec::new();
    for r in rows {
        if !keys.contains(&key(r)) {
            keys.push(key(r));
        }
    }
    for k in keys {
        let group: Vec<&RunRow> = rows
            .iter()
            .filter(|r| key(r) == k && r.lane_changes_per_vehicle.is_some())
            .collect();
        let mean = |value: &dyn Fn(&RunRow) -> Option<f64>| {
            let v: Vec<f64> = group.iter().filter_map(|r| value(r)).collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let two = |x: Option<f64>| opt(x.map(|x| format!("{x:.2}")));
        let by_class: Vec<Option<f64>> = (0..3)
            .map(|c| mean(&|r| r.lane_changes_by_class[c]))
            .collect();
        let shares: Vec<Option<f64>> = (0..3).map(|q| mean(&|r| r.lane_shares[q])).collect();
        let (composition, n, r, density) = k;
        let _ = writeln!(
            out,
            "{:>5} {:>4} {:>5} {:>6} {:>5} {:>7} {:>7} {:>17} {:>17} {:>10}",
            composition,
            opt(n),
            opt(r.map(f64::from_bits)),
            f64::from_bits(density),
            group.len(),
            two(mean(&|r| r.lane_changes_per_vehicle)),
            two(mean(&|r| r.lane_changes_per_vehicle_window)),
            slashed(&by_class),
            slashed(&shares),
            two(mean(&|r| r.most_used_lane_share)),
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
        let table = format_runs_table(&run_rows());
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(lines.len(), 3, "{table}");
        assert!(lines[0]
            .starts_with(" comp    n     r      D  seed  q [veh/h]  free flow v [km/h]  LC/veh"));
        assert!(lines[0].ends_with("lanes right→left  most used"), "{table}");
        assert!(
            lines[1].starts_with(
                "  acc                20     3       2266       2301    113.5    2.50"
            ),
            "{table}"
        );
        assert!(
            lines[1].ends_with("1.00/3.00/3.50    0.25/0.50/0.25       0.75"),
            "{table}"
        );
        // a two-lane ring of two classes, collided: no q, no v, two classes and two lanes
        assert!(
            lines[2].starts_with(
                "    P    8   0.5     60     1                  6900             0.12"
            ),
            "{table}"
        );
        assert!(
            lines[2].ends_with("0.25/0.00         0.62/0.38       1.00  COLLIDED"),
            "{table}"
        );
        // a row from before the lane statistics: those cells are empty
        let old = RunRow {
            lane_changes_per_vehicle: None,
            lane_changes_per_vehicle_window: None,
            lane_changes_by_class: [None; 3],
            lane_shares: [None; 3],
            most_used_lane_share: None,
            ..run_rows()[0].clone()
        };
        let line = format_runs_table(&[old]).lines().nth(1).unwrap().to_owned();
        assert_eq!(
            line.trim_end(),
            lines[1][..lines[1].find("    2.50").unwrap()].trim_end()
        );
    }

    /// Two seeds of one experiment average; a row without lane statistics is left out of
    /// the mean, a group of such rows shows empty cells.
    #[test]
    fn lane_table_averages_the_seeds_of_an_experiment() {
        let a = run_rows()[0].clone();
        let b = RunRow {
            seed: 4,
            lane_changes_per_vehicle: Some(3.5),
            lane_changes_by_class: [Some(2.0), Some(4.0), Some(4.5)],
            lane_shares: [Some(0.75), Some(0.0), Some(0.25)],
            most_used_lane_share: Some(1.0),
            ..a.clone()
        };
        let old = RunRow {
            seed: 5,
            lane_changes_per_vehicle: None,
            ..a.clone()
        };
        let other = RunRow {
            density: 40.0,
            lane_changes_per_vehicle: None,
            ..a.clone()
        };
        let table = format_lane_table(&[a, b, old, other]);
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(lines.len(), 3, "{table}");
        // (2.5 + 3.5) / 2, (1.5 + 1.5) / 2, classes and shares element by element
        assert!(
            lines[1].starts_with("  acc                20     2    3.00    1.50"),
            "{table}"
        );
        assert!(
            lines[1].ends_with("1.50/3.50/4.00    0.50/0.25/0.25       0.88"),
            "{table}"
        );
        assert_eq!(lines[2].trim_end(), "  acc                40     0");
    }
}
