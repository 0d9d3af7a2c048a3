//! Configuration generators (SPEC §4): every configuration over an alphabet, lazily.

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
        let mut letters: Vec<ControllerKind> = Vec::new();
        for k in alphabet {
            if *k != ControllerKind::Independent && !letters.contains(k) {
                letters.push(*k);
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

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
}
