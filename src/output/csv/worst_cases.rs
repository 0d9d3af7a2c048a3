//! `worst_cases.csv`: for each selection (scenario, N, alphabet) the configuration picked
//! by each criterion of [`WORST_CASE_CRITERIA`] (worst Δa(c), worst Δd(c), best η_c).
//! Written only (nothing reads it back).

use crate::metrics::ConfigMetrics;

/// A metric of a configuration's row (Δa(c), Δd(c), η_c…).
pub type MetricKey = fn(&ConfigMetrics) -> f64;

/// The criteria of `worst_cases.csv`, in its order: name, metric, and whether the lowest
/// value is the pick (worst Δa(c), worst Δd(c)) or the highest (best η_c).
pub const WORST_CASE_CRITERIA: [(&str, MetricKey, bool); 3] = [
    ("worst_delta_a", |m| m.delta_a, true),
    ("worst_delta_d", |m| m.delta_d, true),
    ("best_eta", |m| m.eta, false),
];

/// The row with the extreme value of `key`: the lowest if `lowest`, else the highest
/// (NaN ignored; ties to the first).
pub fn extreme_by<'a>(
    rows: impl IntoIterator<Item = &'a ConfigMetrics>,
    key: impl Fn(&ConfigMetrics) -> f64,
    lowest: bool,
) -> Option<&'a ConfigMetrics> {
    let mut best: Option<&ConfigMetrics> = None;
    for m in rows {
        let v = key(m);
        if v.is_nan() {
            continue;
        }
        let better = match best {
            None => true,
            Some(b) if lowest => v < key(b),
            Some(b) => v > key(b),
        };
        if better {
            best = Some(m);
        }
    }
    best
}

/// The columns of `worst_cases.csv` (no line end).
pub const WORST_CASES_HEADER: &str =
    "scenario,n,alphabet,criterion,config,delta_a,delta_a_vehicle,delta_d,delta_d_vehicle,eta";

/// The cells of one `worst_cases.csv` row under [`WORST_CASES_HEADER`] (no line end):
/// the selection (scenario, N, alphabet), the criterion and the picked row's
/// configuration, Δa(c) and its vehicle, Δd(c) and its vehicle, η_c.
pub fn worst_case_cells(
    scenario: impl std::fmt::Display,
    n: usize,
    alphabet: &str,
    criterion: &str,
    m: &ConfigMetrics,
) -> String {
    format!(
        "{scenario},{n},{alphabet},{criterion},{},{},{},{},{},{}",
        m.config, m.delta_a, m.delta_a_vehicle, m.delta_d, m.delta_d_vehicle, m.eta
    )
}

/// The picks of [`WORST_CASE_CRITERIA`] among `rows`, in the criteria's order: the row
/// with the worst Δa(c), the one with the worst Δd(c) and the one with the best η_c (NaN
/// ignored, ties to the first; a criterion without a finite-or-infinite value is left out).
pub fn worst_cases<'a, I>(rows: I) -> Vec<(&'static str, &'a ConfigMetrics)>
where
    I: IntoIterator<Item = &'a ConfigMetrics>,
    I::IntoIter: Clone,
{
    let rows = rows.into_iter();
    WORST_CASE_CRITERIA
        .iter()
        .filter_map(|&(criterion, key, lowest)| {
            extreme_by(rows.clone(), key, lowest).map(|m| (criterion, m))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::fixtures::study;

    #[test]
    fn picks_and_cells_follow_the_header() {
        let rows = study().configs;
        let picks = worst_cases(&rows);
        let picked: Vec<(&str, String)> = picks
            .iter()
            .map(|(c, m)| (*c, m.config.to_string()))
            .collect();
        // Δa(c): -PL 0.5, -LP -0.25, -GG 0 → -LP; Δd(c): -1, 0, -7.5 → -GG; η: 3.05 → -PL
        assert_eq!(
            picked,
            [
                ("worst_delta_a", "-LP".to_owned()),
                ("worst_delta_d", "-GG".to_owned()),
                ("best_eta", "-PL".to_owned())
            ]
        );
        let (criterion, m) = picks[1];
        let cells = worst_case_cells(m.scenario, m.n(), "PLG", criterion, m);
        assert_eq!(cells, "braking,3,PLG,worst_delta_d,-GG,0,1,-7.5,1,0.8");
        assert_eq!(
            cells.split(',').count(),
            WORST_CASES_HEADER.split(',').count()
        );
    }
}
