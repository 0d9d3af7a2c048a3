//! Configuration generators (docs/model.md, *Configurations, egoLeader and topology*): every configuration over an alphabet (lazily), a
//! seeded uniform random sample of distinct ones, the homogeneous ones.

use std::collections::BTreeSet;

use sim_core::rand::RngExt;
use sim_core::RngStreams;

use crate::config::{Configuration, ControllerKind};

/// Every configuration `-X1…X(N−1)` with followers drawn from `alphabet`, in product
/// order: V1 is the most significant position and letters follow the alphabet's order
/// (for `PL`, N = 3: `-PP`, `-PL`, `-LP`, `-LL`). Lazy: N = 16 over three letters
/// (14.3 M configurations) is never materialised.
///
/// ```
/// use vehicles::{topology::AllConfigurations, ControllerKind::{Path, Ploeg}};
/// let all: Vec<String> = AllConfigurations::new(3, &[Path, Ploeg]).map(|c| c.to_string()).collect();
/// assert_eq!(all, ["-PP", "-PL", "-LP", "-LL"]);
/// ```
#[derive(Debug, Clone)]
pub struct AllConfigurations {
    alphabet: Vec<ControllerKind>,
    digits: Vec<usize>,
    remaining: u128,
}

impl AllConfigurations {
    /// All configurations of `n` vehicles (V0 `-` plus n − 1 followers) over `alphabet`
    /// (duplicates removed, order kept). An empty alphabet or n < 2 yields nothing.
    pub fn new(n: usize, alphabet: &[ControllerKind]) -> Self {
        let letters = follower_letters(alphabet);
        let followers = n.saturating_sub(1);
        let remaining = if followers == 0 || letters.is_empty() {
            0
        } else {
            (letters.len() as u128)
                .checked_pow(followers as u32)
                .unwrap_or(u128::MAX)
        };
        Self {
            alphabet: letters,
            digits: vec![0; followers],
            remaining,
        }
    }

    /// How many configurations the iterator will still yield.
    pub fn remaining(&self) -> u128 {
        self.remaining
    }
}

impl Iterator for AllConfigurations {
    type Item = Configuration;

    fn next(&mut self) -> Option<Configuration> {
        if self.remaining == 0 {
            return None;
        }
        self.remaining -= 1;
        let mut kinds = Vec::with_capacity(self.digits.len() + 1);
        kinds.push(ControllerKind::Independent);
        kinds.extend(self.digits.iter().map(|&d| self.alphabet[d]));
        // odometer increment, least significant position last
        for d in self.digits.iter_mut().rev() {
            *d += 1;
            if *d < self.alphabet.len() {
                break;
            }
            *d = 0;
        }
        Configuration::from_kinds(kinds).ok()
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let r = usize::try_from(self.remaining).unwrap_or(usize::MAX);
        (r, usize::try_from(self.remaining).ok())
    }
}

/// Parses an alphabet string such as `PLG` into controller kinds; errors name the
/// position of a bad letter.
pub fn parse_alphabet(letters: &str) -> Result<Vec<ControllerKind>, crate::ConfigError> {
    letters
        .chars()
        .enumerate()
        .map(
            |(position, letter)| match ControllerKind::from_letter(letter) {
                Some(k) if k != ControllerKind::Independent => Ok(k),
                _ => Err(crate::ConfigError::UnknownLetter {
                    config: letters.to_owned(),
                    position,
                    letter,
                }),
            },
        )
        .collect()
}

/// The follower letters of `alphabet`: `Independent` and duplicates removed, order kept
/// (the same rule as [`AllConfigurations::new`]).
fn follower_letters(alphabet: &[ControllerKind]) -> Vec<ControllerKind> {
    let mut letters: Vec<ControllerKind> = Vec::new();
    for k in alphabet {
        if *k != ControllerKind::Independent && !letters.contains(k) {
            letters.push(*k);
        }
    }
    letters
}

/// A seeded uniform random sample of `k` distinct configurations `-X1…X(N−1)` of `n`
/// vehicles over `alphabet` (duplicates and `-` removed from it, as in
/// [`AllConfigurations`]).
///
/// Each candidate draws its follower letters V1, V2, … one after another, uniformly from
/// the alphabet, from the generator `RngStreams::new(seed).stream("config-sample")`
/// (a fixed-algorithm PCG, sampled through `u32` ranges: the same sample on every
/// machine); a candidate equal to an earlier one is rejected and redrawn. The result is
/// in draw order (the order the distinct candidates first appeared), so a smaller `k`
/// with the same seed gives a prefix of a larger one. If `k` is at least the number of
/// configurations, all of them are returned in product order ([`AllConfigurations`]).
/// `n < 2` or an empty alphabet gives nothing.
///
/// Rejection makes the cost grow like `total · ln(total / (total − k))` draws: cheap when
/// `k` is a small fraction of the 3^(N−1) configurations, as in the study.
///
/// ```
/// use vehicles::topology::{parse_alphabet, sample_configurations};
/// let plg = parse_alphabet("PLG")?;
/// let sample = sample_configurations(8, &plg, 100, 7);
/// assert_eq!(sample.len(), 100);
/// assert_eq!(sample, sample_configurations(8, &plg, 100, 7));
/// assert_eq!(sample[..10], sample_configurations(8, &plg, 10, 7)[..]);
/// assert_eq!(sample_configurations(3, &plg, 100, 7).len(), 9); // all of them
/// # Ok::<(), vehicles::ConfigError>(())
/// ```
pub fn sample_configurations(
    n: usize,
    alphabet: &[ControllerKind],
    k: usize,
    seed: u64,
) -> Vec<Configuration> {
    let all = AllConfigurations::new(n, alphabet);
    if all.remaining() <= k as u128 {
        return all.collect();
    }
    let letters = follower_letters(alphabet);
    let choices = u32::try_from(letters.len()).expect("an alphabet of at most 4 letters");
    let mut rng = RngStreams::new(seed).stream("config-sample");
    let mut seen: BTreeSet<Configuration> = BTreeSet::new();
    let mut sample = Vec::with_capacity(k);
    while sample.len() < k {
        let mut kinds = Vec::with_capacity(n);
        kinds.push(ControllerKind::Independent);
        for _ in 1..n {
            kinds.push(letters[rng.random_range(0..choices) as usize]);
        }
        let config = Configuration::from_kinds(kinds).expect("followers are never `-`");
        if seen.insert(config.clone()) {
            sample.push(config);
        }
    }
    sample
}

/// The homogeneous configurations `-XX…X` of `n` vehicles, one per follower letter of
/// `alphabet` (duplicates and `-` removed, alphabet order). `n < 2` gives nothing.
///
/// ```
/// use vehicles::topology::{homogeneous_configurations, parse_alphabet};
/// let all: Vec<String> = homogeneous_configurations(4, &parse_alphabet("PLGP")?)
///     .iter().map(|c| c.to_string()).collect();
/// assert_eq!(all, ["-PPP", "-LLL", "-GGG"]);
/// # Ok::<(), vehicles::ConfigError>(())
/// ```
pub fn homogeneous_configurations(n: usize, alphabet: &[ControllerKind]) -> Vec<Configuration> {
    if n < 2 {
        return Vec::new();
    }
    follower_letters(alphabet)
        .into_iter()
        .map(|kind| Configuration::homogeneous(n, kind))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yields_all_distinct_configurations() {
        let plg = parse_alphabet("PLG").unwrap();
        for n in 2..=8 {
            let all: BTreeSet<String> = AllConfigurations::new(n, &plg)
                .map(|c| c.to_string())
                .collect();
            assert_eq!(all.len(), 3usize.pow(n as u32 - 1), "n = {n}");
            assert!(all.iter().all(|c| c.len() == n && c.starts_with('-')));
        }
    }

    #[test]
    fn is_lazy_for_sixteen() {
        let mut it = AllConfigurations::new(16, &parse_alphabet("PLG").unwrap());
        assert_eq!(it.remaining(), 14_348_907);
        assert_eq!(it.next().unwrap().to_string(), "-PPPPPPPPPPPPPPP");
        assert_eq!(it.next().unwrap().to_string(), "-PPPPPPPPPPPPPPL");
        assert_eq!(it.remaining(), 14_348_905);
    }

    #[test]
    fn bad_alphabet_letter_is_named() {
        let e = parse_alphabet("PXG").unwrap_err();
        assert!(e.to_string().contains("position 1"), "{e}");
        assert!(parse_alphabet("P-").is_err());
    }
    /// First five of `sample_configurations(16, PLG, 1000, 1)`. Re-mint (only after a
    /// deliberate change of the sampling) with
    /// `cargo test -p vehicles -- --ignored --nocapture print_sample_golden`.
    const SAMPLE_GOLDEN: [&str; 5] = [
        "-LPPPPLLLGPLGLGP",
        "-LLLLLLGPGGLPPGG",
        "-PLPLGPLGPGLGLGG",
        "-GGPGPPLGGGGPLLP",
        "-PPPGGPGLPPPGLGL",
    ];

    #[test]
    fn sample_is_pinned() {
        let plg = parse_alphabet("PLG").unwrap();
        let sample: Vec<String> = sample_configurations(16, &plg, 1000, 1)
            .iter()
            .take(5)
            .map(|c| c.to_string())
            .collect();
        assert_eq!(sample, SAMPLE_GOLDEN);
    }

    #[test]
    #[ignore = "prints the golden sample; run with --ignored --nocapture"]
    fn print_sample_golden() {
        let plg = parse_alphabet("PLG").unwrap();
        for c in sample_configurations(16, &plg, 1000, 1).iter().take(5) {
            println!("\"{c}\",");
        }
    }

    #[test]
    fn sample_is_distinct_and_well_formed() {
        let plg = parse_alphabet("PLG").unwrap();
        for (n, k) in [(4, 20), (8, 500), (16, 1000)] {
            let sample = sample_configurations(n, &plg, k, 3);
            assert_eq!(sample.len(), k);
            let distinct: BTreeSet<&Configuration> = sample.iter().collect();
            assert_eq!(distinct.len(), k, "n = {n}");
            for c in &sample {
                assert_eq!(c.len(), n);
                assert_eq!(c.kind(0), ControllerKind::Independent);
                assert!(c.kinds()[1..].iter().all(|k| plg.contains(k)));
            }
        }
        // another seed, another sample
        assert_ne!(
            sample_configurations(16, &plg, 10, 3),
            sample_configurations(16, &plg, 10, 4)
        );
    }

    #[test]
    fn sample_covers_all_when_k_reaches_total() {
        let plg = parse_alphabet("PLG").unwrap();
        let all: Vec<Configuration> = AllConfigurations::new(4, &plg).collect();
        assert_eq!(sample_configurations(4, &plg, 27, 9), all);
        assert_eq!(sample_configurations(4, &plg, 1000, 9), all);
        // one short of everything: still distinct, every draw valid
        let almost = sample_configurations(4, &plg, 26, 9);
        assert_eq!(almost.iter().collect::<BTreeSet<_>>().len(), 26);
        assert!(sample_configurations(1, &plg, 5, 9).is_empty());
        assert!(sample_configurations(5, &[], 5, 9).is_empty());
        assert!(sample_configurations(5, &plg, 0, 9).is_empty());
    }

    #[test]
    fn sample_letters_are_roughly_uniform() {
        let plg = parse_alphabet("PLG").unwrap();
        let sample = sample_configurations(16, &plg, 1000, 11);
        for kind in &plg {
            let count = sample
                .iter()
                .flat_map(|c| c.kinds()[1..].iter())
                .filter(|k| *k == kind)
                .count();
            // 15 000 letters, expected 5000 each, σ ≈ 58
            assert!((4700..5300).contains(&count), "{kind}: {count}");
        }
    }

    #[test]
    fn homogeneous_one_per_letter() {
        let plg = parse_alphabet("PLG").unwrap();
        let h: Vec<String> = homogeneous_configurations(5, &plg)
            .iter()
            .map(|c| c.to_string())
            .collect();
        assert_eq!(h, ["-PPPP", "-LLLL", "-GGGG"]);
        assert!(homogeneous_configurations(1, &plg).is_empty());
        assert!(homogeneous_configurations(5, &[]).is_empty());
    }
}
