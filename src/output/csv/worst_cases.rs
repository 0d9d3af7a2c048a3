//! `worst_cases.csv`: for each selection (scenario, N, alphabet) the configuration picked
//! by each criterion of [`WORST_CASE_CRITERIA`] (worst Δa(c), worst Δd(c), best η_c).
//! Written only (nothing reads it back).

use crate::metrics::{is_defined, worst_first, ConfigMetrics};

/// A metric of a configuration's row (Δa(c), Δd(c), η_c…).
pub type MetricKey = fn(&ConfigMetrics) -> f64;

/// The criteria of `worst_cases.csv`, in its order: name, metric, and whether the lowest
/// value is the pick (worst Δa(c), worst Δd(c)) or the highest (best η_c).
pub const WORST_CASE_CRITERIA: [(&str, MetricKey, bool); 3] = [
    ("worst_delta_a", |m| m.delta_a, true),
    ("worst_delta_d", |m| m.delta_d, true),
    ("best_eta", |m| m.eta, false),
];

/// The row with the extreme value of `key`: the lowest if `lowest` (a worst pick: a
/// collided row before any other, [`worst_first`]), else the highest (a best pick: among
/// the rows where `key` is defined, [`is_defined`]; a collided row is never a best).
/// Ties go to the first.
pub fn extreme_by<'a>(
    rows: impl IntoIterator<Item = &'a ConfigMetrics>,
    key: impl Fn(&ConfigMetrics) -> f64,
    lowest: bool,
) -> Option<&'a ConfigMetrics> {
    if lowest {
        return rows.into_iter().min_by(|a, b| worst_first(a, b, &key));
    }
    let mut best: Option<&ConfigMetrics> = None;
    for m in rows {
        let v = key(m);
        if !is_defined(m, v) {
            continue;
        }
        if best.is_none_or(|b| v > key(b)) {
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
/// configuration, Δa(c) and its vehicle, Δd(c) and its vehicle, η_c (an undefined
/// metric, NaN, is an empty cell: the picked configuration collided).
pub fn worst_case_cells(
    scenario: impl std::fmt::Display,
    n: usize,
    alphabet: &str,
    criterion: &str,
    m: &ConfigMetrics,
) -> String {
    format!(
        "{scenario},{n},{alphabet},{criterion},{},{},{},{},{},{}",
        m.config,
        metric_cell(m.delta_a),
        m.delta_a_vehicle,
        metric_cell(m.delta_d),
        m.delta_d_vehicle,
        metric_cell(m.eta)
    )
}

/// A metric's cell: empty for an undefined one (NaN), else the shortest round-trip number.
fn metric_cell(value: f64) -> String {
    if value.is_nan() {
        String::new()
    } else {
        value.to_string()
    }
}

/// The picks of [`WORST_CASE_CRITERIA`] among `rows`, in the criteria's order: the row
/// with the worst Δa(c), the one with the worst Δd(c) and the one with the best η_c
/// ([`extreme_by`]: a collided configuration is always the worst, never the best; ties to
/// the first; a criterion with no row to pick is left out), then every collided
/// configuration not picked yet, under [`COLLIDED_CRITERION`].
pub fn worst_cases<'a, I>(rows: I) -> Vec<(&'static str, &'a ConfigMetrics)>
where
    I: IntoIterator<Item = &'a ConfigMetrics>,
    I::IntoIter: Clone,
{
    let rows = rows.into_iter();
    let mut picks: Vec<(&'static str, &'a ConfigMetrics)> = WORST_CASE_CRITERIA
        .iter()
        .filter_map(|&(criterion, key, lowest)| {
            extreme_by(rows.clone(), key, lowest).map(|m| (criterion, m))
        })
        .collect();
    for m in rows.filter(|m| m.collided) {
        if picks.iter().all(|(_, p)| !std::ptr::eq(*p, m)) {
            picks.push((COLLIDED_CRITERION, m));
        }
    }
    picks
}

/// The criterion of a collided configuration that no other criterion picked: every
/// collided configuration is listed as a worst case.
pub const COLLIDED_CRITERION: &str = "collided";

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
        // -GG collided: the worst on both Δ criteria whatever the others' values, never
        // the best η (3.05 → -PL)
        assert_eq!(
            picked,
            [
                ("worst_delta_a", "-GG".to_owned()),
                ("worst_delta_d", "-GG".to_owned()),
                ("best_eta", "-PL".to_owned())
            ]
        );
        let (criterion, m) = picks[1];
        let cells = worst_case_cells(m.scenario, m.n(), "PLG", criterion, m);
        assert_eq!(cells, "braking,3,PLG,worst_delta_d,-GG,,2,,2,");
        // without the collided row: the lowest Δa(c) and Δd(c)
        let clean = worst_cases(&rows[..2]);
        let picked: Vec<String> = clean.iter().map(|(_, m)| m.config.to_string()).collect();
        assert_eq!(picked, ["-LP", "-PL", "-PL"]);
        // every collided row is listed, the ones no criterion picked as `collided`
        let mut two = rows.clone();
        two.push(two[2].clone());
        two[3].config = "-LL".parse().unwrap();
        let picks = worst_cases(&two);
        assert_eq!(picks.len(), 4);
        assert_eq!(picks[3].0, COLLIDED_CRITERION);
        assert_eq!(picks[3].1.config.to_string(), "-LL");
        assert_eq!(
            cells.split(',').count(),
            WORST_CASES_HEADER.split(',').count()
        );
    }
}
