//! `worst_cases.csv`: for each selection (scenario, N, alphabet) the configuration picked
//! by each criterion of [`WORST_CASE_CRITERIA`] (worst Δa(c), worst Δd(c), best η_c).
//! Written only (nothing reads it back).

use vehicles::Configuration;

use crate::metrics::{is_defined, worst_first, ConfigMetrics};
use crate::platoon::scenario::ScenarioKind;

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

/// One configuration's metrics over several beacon-phase seeds (the `--seeds` of the
/// `worst_cases` experiment): min, median and max of Δa(c), Δd(c) and η_c over the
/// seeds. The median is the lower middle value, so that each of the three is one seed's
/// own value. A configuration that collided under any seed is collided: every value is
/// NaN (empty cells, `n/a` in tables) and [`SeedSpread::collided_seeds`] counts those
/// seeds; a metric that is NaN under some seed (a collided baseline) is NaN.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedSpread {
    /// Its rows' scenario.
    pub scenario: ScenarioKind,
    /// The configuration.
    pub config: Configuration,
    /// Seeds it ran under.
    pub seeds: usize,
    /// Seeds under which it collided.
    pub collided_seeds: usize,
    /// Δa(c): min, median, max.
    pub delta_a: [f64; 3],
    /// Δd(c): min, median, max.
    pub delta_d: [f64; 3],
    /// η_c: min, median, max.
    pub eta: [f64; 3],
}

impl SeedSpread {
    /// The spread of `runs`, the configuration's row under each seed; `None` if there
    /// are none.
    pub fn of(runs: &[&ConfigMetrics]) -> Option<Self> {
        let first = runs.first()?;
        let collided_seeds = runs.iter().filter(|m| m.collided).count();
        let spread = |key: MetricKey| -> [f64; 3] {
            let mut v: Vec<f64> = runs.iter().map(|m| key(m)).collect();
            if collided_seeds > 0 || v.iter().any(|x| x.is_nan()) {
                return [f64::NAN; 3];
            }
            v.sort_by(f64::total_cmp);
            [v[0], v[(v.len() - 1) / 2], v[v.len() - 1]]
        };
        Some(Self {
            scenario: first.scenario,
            config: first.config.clone(),
            seeds: runs.len(),
            collided_seeds,
            delta_a: spread(|m| m.delta_a),
            delta_d: spread(|m| m.delta_d),
            eta: spread(|m| m.eta),
        })
    }

    /// Whether it collided under any seed.
    pub fn collided(&self) -> bool {
        self.collided_seeds > 0
    }

    /// The row the criteria rank: the medians, collided if it collided under any seed.
    fn ranked(&self) -> ConfigMetrics {
        ConfigMetrics {
            scenario: self.scenario,
            config: self.config.clone(),
            delta_a: self.delta_a[1],
            delta_a_vehicle: 0,
            delta_a_peak: f64::NAN,
            delta_a_peak_vehicle: 0,
            delta_d: self.delta_d[1],
            delta_d_vehicle: 0,
            eta: self.eta[1],
            collided: self.collided(),
            vehicles: Vec::new(),
        }
    }
}

/// The picks of [`worst_cases`] among `spreads`, ranked by their medians: the worst
/// median Δa(c), the worst median Δd(c), the best median η_c (a configuration collided
/// under any seed is always a worst, never the best), then every collided one not picked
/// yet.
pub fn seed_spread_picks(spreads: &[SeedSpread]) -> Vec<(&'static str, &SeedSpread)> {
    let ranked: Vec<ConfigMetrics> = spreads.iter().map(SeedSpread::ranked).collect();
    worst_cases(&ranked)
        .into_iter()
        .filter_map(|(criterion, m)| {
            let k = ranked.iter().position(|r| std::ptr::eq(r, m))?;
            Some((criterion, &spreads[k]))
        })
        .collect()
}

/// The columns of `worst_cases.csv` over several seeds (no line end).
pub const SEED_SPREAD_HEADER: &str = "scenario,n,alphabet,criterion,config,seeds,\
    delta_a_min,delta_a_median,delta_a_max,delta_d_min,delta_d_median,delta_d_max,\
    eta_min,eta_median,eta_max,collided_seeds";

/// The cells of one row under [`SEED_SPREAD_HEADER`] (no line end); an undefined value
/// (NaN) is an empty cell.
pub fn seed_spread_cells(
    scenario: impl std::fmt::Display,
    n: usize,
    alphabet: &str,
    criterion: &str,
    s: &SeedSpread,
) -> String {
    let mut cells = format!(
        "{scenario},{n},{alphabet},{criterion},{},{}",
        s.config, s.seeds
    );
    for v in s.delta_a.iter().chain(&s.delta_d).chain(&s.eta) {
        cells.push(',');
        cells.push_str(&metric_cell(*v));
    }
    cells.push_str(&format!(",{}", s.collided_seeds));
    cells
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

    #[test]
    fn spreads_over_seeds_keep_collisions_unmistakable() {
        let a = study().configs;
        let mut b = a.clone();
        // under the second seed -PL keeps 0.5 m less and -LP collides
        b[0].delta_d -= 0.5;
        b[1].collided = true;
        b[1].delta_a = f64::NAN;
        b[1].delta_d = f64::NAN;
        b[1].eta = f64::NAN;
        let spreads: Vec<SeedSpread> = (0..3)
            .map(|k| SeedSpread::of(&[&a[k], &b[k]]).unwrap())
            .collect();
        let pl = &spreads[0];
        assert_eq!(
            pl.delta_d,
            [a[0].delta_d - 0.5, a[0].delta_d - 0.5, a[0].delta_d]
        );
        assert_eq!(pl.eta, [a[0].eta; 3]);
        assert!(!pl.collided());
        // collided under one seed or both: collided, every value undefined
        for (s, seeds) in [(&spreads[1], 1), (&spreads[2], 2)] {
            assert!(s.collided() && s.collided_seeds == seeds);
            assert!(s
                .delta_a
                .iter()
                .chain(&s.delta_d)
                .chain(&s.eta)
                .all(|v| v.is_nan()));
        }
        let picks = seed_spread_picks(&spreads);
        let picked: Vec<(&str, String)> = picks
            .iter()
            .map(|(c, s)| (*c, s.config.to_string()))
            .collect();
        // the collided ones are the worst and all listed, never the best
        assert_eq!(
            picked,
            [
                ("worst_delta_a", "-LP".to_owned()),
                ("worst_delta_d", "-LP".to_owned()),
                ("best_eta", "-PL".to_owned()),
                (COLLIDED_CRITERION, "-GG".to_owned()),
            ]
        );
        let cells = seed_spread_cells("braking", 3, "PLG", "collided", &spreads[1]);
        assert_eq!(cells, "braking,3,PLG,collided,-LP,2,,,,,,,,,,1");
        assert_eq!(
            cells.split(',').count(),
            SEED_SPREAD_HEADER.split(',').count()
        );
    }
}
