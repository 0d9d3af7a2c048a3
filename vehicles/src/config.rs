//! Controller letters, configuration strings (`-PLG…`) and the egoLeader election (docs/model.md, *Conventions and units*, *Configurations, egoLeader and topology*).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// The control law a vehicle of a platoon runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum ControllerKind {
    /// `-`: V0, driving independently by its own speed profile.
    Independent,
    /// `A`: ACC (constant time headway, radar only).
    Acc,
    /// `L`: PLOEG CACC.
    Ploeg,
    /// `P`: PATH CACC (constant spacing).
    Path,
    /// `G`: GSBL bidirectional CACC.
    Gsbl,
}

impl ControllerKind {
    /// All follower kinds, in letter order A, L, P, G.
    pub const FOLLOWERS: [ControllerKind; 4] = [Self::Acc, Self::Ploeg, Self::Path, Self::Gsbl];

    /// Every kind, V0's first, in the order of [`index`](Self::index).
    pub const ALL: [ControllerKind; 5] = [
        Self::Independent,
        Self::Acc,
        Self::Ploeg,
        Self::Path,
        Self::Gsbl,
    ];

    /// Position of this kind in [`ALL`](Self::ALL) (for tables indexed by kind).
    pub const fn index(self) -> usize {
        match self {
            Self::Independent => 0,
            Self::Acc => 1,
            Self::Ploeg => 2,
            Self::Path => 3,
            Self::Gsbl => 4,
        }
    }

    /// The configuration letter of this kind.
    pub const fn letter(self) -> char {
        match self {
            Self::Independent => '-',
            Self::Acc => 'A',
            Self::Ploeg => 'L',
            Self::Path => 'P',
            Self::Gsbl => 'G',
        }
    }

    /// Parses one configuration letter (upper case only).
    pub fn from_letter(letter: char) -> Option<Self> {
        Some(match letter {
            '-' => Self::Independent,
            'A' => Self::Acc,
            'L' => Self::Ploeg,
            'P' => Self::Path,
            'G' => Self::Gsbl,
            _ => return None,
        })
    }

    /// The letter as a label (`"-"`, `"A"`, `"L"`, `"P"`, `"G"`): the `controller` column
    /// of the CSV outputs and the ring's composition label of a homogeneous follower set.
    pub const fn label(self) -> &'static str {
        match self {
            Self::Independent => "-",
            Self::Acc => "A",
            Self::Ploeg => "L",
            Self::Path => "P",
            Self::Gsbl => "G",
        }
    }

    /// Parses a [`label`](Self::label): exactly one configuration letter.
    ///
    /// ```
    /// use vehicles::ControllerKind;
    /// assert_eq!(ControllerKind::from_label("L"), Some(ControllerKind::Ploeg));
    /// assert_eq!(ControllerKind::from_label("LL"), None);
    /// for kind in ControllerKind::ALL {
    ///     assert_eq!(ControllerKind::from_label(kind.label()), Some(kind));
    ///     assert_eq!(kind.label().chars().next(), Some(kind.letter()));
    /// }
    /// ```
    pub fn from_label(label: &str) -> Option<Self> {
        let mut chars = label.chars();
        match (chars.next(), chars.next()) {
            (Some(letter), None) => Self::from_letter(letter),
            _ => None,
        }
    }

    /// Human-readable name (`ACC`, `PLOEG`, …).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Independent => "leader",
            Self::Acc => "ACC",
            Self::Ploeg => "PLOEG",
            Self::Path => "PATH",
            Self::Gsbl => "GSBL",
        }
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.letter())
    }
}

/// Why a configuration string was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The string was empty.
    #[error("empty configuration: give one letter per vehicle, e.g. `-PLP`")]
    Empty,
    /// A letter that names no controller.
    #[error("configuration `{config}`: unknown controller letter `{letter}` at position {position} (V{position}); use - A L P G")]
    UnknownLetter {
        /// The whole string.
        config: String,
        /// Zero-based position (= vehicle index).
        position: usize,
        /// The offending character.
        letter: char,
    },
    /// `-` somewhere other than position 0.
    #[error("configuration `{config}`: `-` (independent driver) is only allowed at position 0, found at position {position}")]
    IndependentNotFirst {
        /// The whole string.
        config: String,
        /// Zero-based position of the misplaced `-`.
        position: usize,
    },
}

/// A platoon configuration: one controller per vehicle, V0 first (docs/model.md, *Conventions and units*).
///
/// ```
/// use vehicles::{Configuration, ControllerKind};
/// let c: Configuration = "-PLP".parse().unwrap();
/// assert_eq!(c.len(), 4);
/// assert_eq!(c.kind(2), ControllerKind::Ploeg);
/// assert_eq!(c.to_string(), "-PLP");
/// let err = "-PXP".parse::<Configuration>().unwrap_err();
/// assert!(err.to_string().contains("position 2"));
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Configuration {
    kinds: Vec<ControllerKind>,
}

impl Configuration {
    /// Builds a configuration from kinds (`Independent` only at index 0).
    pub fn from_kinds(kinds: Vec<ControllerKind>) -> Result<Self, ConfigError> {
        if kinds.is_empty() {
            return Err(ConfigError::Empty);
        }
        if let Some(position) = kinds
            .iter()
            .skip(1)
            .position(|k| *k == ControllerKind::Independent)
        {
            return Err(ConfigError::IndependentNotFirst {
                config: kinds.iter().map(|k| k.letter()).collect(),
                position: position + 1,
            });
        }
        Ok(Self { kinds })
    }

    /// The homogeneous configuration `-XXX…` of `n` vehicles with followers of `kind`.
    pub fn homogeneous(n: usize, kind: ControllerKind) -> Self {
        let mut kinds = vec![kind; n.max(1)];
        kinds[0] = ControllerKind::Independent;
        Self { kinds }
    }

    /// Number of vehicles.
    pub fn len(&self) -> usize {
        self.kinds.len()
    }

    /// Always false: a configuration has at least one vehicle.
    pub fn is_empty(&self) -> bool {
        self.kinds.is_empty()
    }

    /// Controller of vehicle `i`. Panics if `i >= len()`.
    pub fn kind(&self, i: usize) -> ControllerKind {
        self.kinds[i]
    }

    /// All controllers, V0 first.
    pub fn kinds(&self) -> &[ControllerKind] {
        &self.kinds
    }

    /// The egoLeader of every vehicle (docs/model.md, *Configurations, egoLeader and topology*): the nearest vehicle ahead whose
    /// controller differs, `j = max{j < i : CTR_j ≠ CTR_i}`; `None` where there is none.
    /// With `election = false` every vehicle behind V0 uses V0 (the study's "without
    /// election" comparison).
    ///
    /// ```
    /// use vehicles::Configuration;
    /// let c: Configuration = "-PLPP".parse().unwrap();
    /// assert_eq!(c.ego_leaders(true), vec![None, Some(0), Some(1), Some(2), Some(2)]);
    /// assert_eq!(c.ego_leaders(false), vec![None, Some(0), Some(0), Some(0), Some(0)]);
    /// ```
    pub fn ego_leaders(&self, election: bool) -> Vec<Option<usize>> {
        let mut leaders = vec![None; self.len()];
        elect_ego_leaders(&self.kinds, election, &mut leaders);
        leaders
    }
}

/// [`Configuration::ego_leaders`] of the kinds `kinds` (V0 first) written into `out`
/// (`out.len() == kinds.len()`), without allocating: the one egoLeader election, also
/// used by the analysis's screens of millions of configurations.
#[inline]
pub fn elect_ego_leaders(kinds: &[ControllerKind], election: bool, out: &mut [Option<usize>]) {
    for (i, slot) in out.iter_mut().enumerate().take(kinds.len()) {
        *slot = if election {
            (0..i).rev().find(|&j| kinds[j] != kinds[i])
        } else if i == 0 {
            None
        } else {
            Some(0)
        };
    }
}

impl Configuration {
    /// Each vehicle's neighbours within this single platoon (predecessor, follower,
    /// egoLeader under the given election rule).
    pub fn roles(&self, election: bool) -> Vec<crate::Role> {
        let n = self.len();
        self.ego_leaders(election)
            .into_iter()
            .enumerate()
            .map(|(i, leader)| crate::Role {
                has_predecessor: i > 0,
                has_follower: i + 1 < n,
                has_leader: leader.is_some(),
            })
            .collect()
    }
}

impl FromStr for Configuration {
    type Err = ConfigError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut kinds = Vec::with_capacity(s.len());
        for (position, letter) in s.chars().enumerate() {
            match ControllerKind::from_letter(letter) {
                Some(kind) => kinds.push(kind),
                None => {
                    return Err(ConfigError::UnknownLetter {
                        config: s.to_owned(),
                        position,
                        letter,
                    })
                }
            }
        }
        Self::from_kinds(kinds)
    }
}

impl TryFrom<String> for Configuration {
    type Error = ConfigError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<Configuration> for String {
    fn from(c: Configuration) -> String {
        c.to_string()
    }
}

impl fmt::Display for Configuration {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for k in &self.kinds {
            write!(f, "{}", k.letter())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_unknown_letter_with_position() {
        let e = "-PLQ".parse::<Configuration>().unwrap_err();
        assert_eq!(
            e,
            ConfigError::UnknownLetter {
                config: "-PLQ".into(),
                position: 3,
                letter: 'Q'
            }
        );
        assert!(matches!(
            "".parse::<Configuration>(),
            Err(ConfigError::Empty)
        ));
        assert!(matches!(
            "-P-P".parse::<Configuration>(),
            Err(ConfigError::IndependentNotFirst { position: 2, .. })
        ));
        // lower case is not silently accepted
        assert!("-plp".parse::<Configuration>().is_err());
    }

    #[test]
    fn election_follows_spec_examples() {
        let c: Configuration = "-GGPP".parse().unwrap();
        assert_eq!(
            c.ego_leaders(true),
            vec![None, Some(0), Some(0), Some(2), Some(2)]
        );
        let c: Configuration = "GGPPPL".parse().unwrap();
        assert_eq!(
            c.ego_leaders(true),
            vec![None, None, Some(1), Some(1), Some(1), Some(4)]
        );
    }

    #[test]
    fn homogeneous_has_independent_head() {
        assert_eq!(
            Configuration::homogeneous(4, ControllerKind::Acc).to_string(),
            "-AAA"
        );
    }
}
