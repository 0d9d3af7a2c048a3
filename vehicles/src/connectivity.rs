//! Connectivity matrices C and C′ of a platoon configuration (docs/model.md, *Configurations, egoLeader and topology*).
//!
//! Row i of C marks the vehicles whose data V_i uses, itself included. The rows are not
//! written per letter here: they come from what each built-in controller says it reads
//! ([`Controller::data_needs`]) in its [`Role`], mapped onto the vehicles of
//! the platoon by [`data_sources`]:
//!
//! | need                                   | column                     |
//! |----------------------------------------|----------------------------|
//! | radar or predecessor beacon            | predecessor V(i−1), if any |
//! | leader beacon                          | egoLeader, if any          |
//! | follower beacon                        | follower V(i+1), if any    |
//! | (always)                               | itself                     |
//!
//! The extended matrix C′ adds a first column for a *virtual leader* (an external speed
//! reference). It is set for a vehicle that has no egoLeader although its controller
//! listens to an egoLeader whenever it has one: the reference then has to come from
//! outside (a GSBL head such as V0 of `GGGGG`).
//!
//! ```
//! use vehicles::connectivity::{connectivity, extended_connectivity};
//! let c = connectivity(&"-PPPP".parse()?, true);
//! assert_eq!(c.rows(), ["10000", "11000", "11100", "10110", "10011"]);
//! assert!(c.is_lower_triangular());
//! let c = extended_connectivity(&"GGGGG".parse()?, true);
//! assert_eq!(c.rows(), ["111000", "111100", "101110", "100111", "100011"]);
//! assert!(!c.is_lower_triangular());
//! # Ok::<(), vehicles::ConfigError>(())
//! ```

use std::fmt;

use nalgebra::DMatrix;

use crate::config::Configuration;
use crate::controller::Controller;
use crate::controllers::{BuiltinController, ControllerParams, Role};

/// Desired speed handed to [`BuiltinController::for_kind`] when only its data needs are
/// asked for (100 km/h; the needs do not depend on it).
const PROBE_SPEED: f64 = 27.8;

/// Whose data one vehicle uses, besides its own (one row of C′).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DataSources {
    /// The predecessor V(i−1) (radar or its beacons).
    pub predecessor: Option<usize>,
    /// The egoLeader (its beacons).
    pub leader: Option<usize>,
    /// The follower V(i+1) (its beacons).
    pub follower: Option<usize>,
    /// An external reference (virtual leader): the controller listens to an egoLeader
    /// whenever it has one, but this vehicle has none.
    pub virtual_leader: bool,
}

/// Each vehicle's [`DataSources`], V0 first, derived from the built-in controllers'
/// [`Controller::data_needs`] in their roles ([`Configuration::roles`]) and the egoLeaders
/// ([`Configuration::ego_leaders`]) under the given election rule.
pub fn data_sources(config: &Configuration, election: bool) -> Vec<DataSources> {
    let params = ControllerParams::default();
    let needs_of =
        |kind, role| BuiltinController::for_kind(kind, role, &params, PROBE_SPEED).data_needs();
    let leaders = config.ego_leaders(election);
    config
        .roles(election)
        .into_iter()
        .zip(leaders)
        .enumerate()
        .map(|(i, (role, leader))| {
            let kind = config.kind(i);
            let needs = needs_of(kind, role);
            // would this law listen to an egoLeader if it had one?
            let wants_leader = needs_of(
                kind,
                Role {
                    has_leader: true,
                    ..role
                },
            )
            .leader_beacon;
            DataSources {
                predecessor: (needs.radar || needs.predecessor_beacon)
                    .then(|| i.checked_sub(1))
                    .flatten(),
                leader: leader.filter(|_| needs.leader_beacon),
                follower: (needs.follower_beacon && role.has_follower).then_some(i + 1),
                virtual_leader: leader.is_none() && wants_leader,
            }
        })
        .collect()
}

/// A 0/1 connectivity matrix of one configuration: C (N×N) or the extended C′ (N×(N+1),
/// column 0 the virtual leader, column j + 1 vehicle V_j).
///
/// A newtype around [`nalgebra::DMatrix<u8>`] (see [`matrix`](Self::matrix)) that also
/// remembers the configuration and the election rule it was built for, so that it can
/// label its rows and columns.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConnectivityMatrix {
    config: Configuration,
    election: bool,
    extended: bool,
    matrix: DMatrix<u8>,
}

/// C (N×N, 0/1): row i marks the vehicles whose data V_i uses, itself included (docs/model.md, *Configurations, egoLeader and topology*).
///
/// ```
/// use vehicles::connectivity::connectivity;
/// let c = connectivity(&"-GGPP".parse()?, true);
/// assert_eq!(c.rows(), ["10000", "11100", "11110", "00110", "00111"]);
/// assert_eq!(c.matrix()[(1, 2)], 1); // V1 (GSBL) uses its follower V2
/// # Ok::<(), vehicles::ConfigError>(())
/// ```
pub fn connectivity(config: &Configuration, election: bool) -> ConnectivityMatrix {
    ConnectivityMatrix::build(config, election, false)
}

/// C′ (N×(N+1), 0/1): C with an extra first column for a virtual leader (external
/// reference), set for vehicles that need an egoLeader and have none (docs/model.md, *Configurations, egoLeader and topology*).
///
/// ```
/// use vehicles::connectivity::extended_connectivity;
/// let c = extended_connectivity(&"GGPPPL".parse()?, true);
/// assert_eq!(c.rows()[0], "1110000");
/// assert!(c.uses_virtual_leader(1) && !c.uses_virtual_leader(2));
/// # Ok::<(), vehicles::ConfigError>(())
/// ```
pub fn extended_connectivity(config: &Configuration, election: bool) -> ConnectivityMatrix {
    ConnectivityMatrix::build(config, election, true)
}

impl ConnectivityMatrix {
    fn build(config: &Configuration, election: bool, extended: bool) -> Self {
        let n = config.len();
        let offset = usize::from(extended);
        let mut matrix = DMatrix::<u8>::zeros(n, n + offset);
        for (i, sources) in data_sources(config, election).into_iter().enumerate() {
            matrix[(i, i + offset)] = 1;
            for j in [sources.predecessor, sources.leader, sources.follower]
                .into_iter()
                .flatten()
            {
                matrix[(i, j + offset)] = 1;
            }
            if extended && sources.virtual_leader {
                matrix[(i, 0)] = 1;
            }
        }
        Self {
            config: config.clone(),
            election,
            extended,
            matrix,
        }
    }

    /// The 0/1 matrix itself.
    pub fn matrix(&self) -> &DMatrix<u8> {
        &self.matrix
    }

    /// Unwraps the 0/1 matrix.
    pub fn into_matrix(self) -> DMatrix<u8> {
        self.matrix
    }

    /// The configuration it describes.
    pub fn configuration(&self) -> &Configuration {
        &self.config
    }

    /// Whether the egoLeader election was on.
    pub fn election(&self) -> bool {
        self.election
    }

    /// True for C′ (virtual-leader column first), false for C.
    pub fn is_extended(&self) -> bool {
        self.extended
    }

    /// Number of vehicles N (= rows).
    pub fn vehicles(&self) -> usize {
        self.matrix.nrows()
    }

    /// Whether V_i uses data of V_j. Panics if `i` or `j` is not a vehicle index.
    pub fn uses(&self, i: usize, j: usize) -> bool {
        assert!(j < self.vehicles(), "no vehicle V{j}");
        self.matrix[(i, j + usize::from(self.extended))] == 1
    }

    /// Whether V_i uses the virtual leader (always false for C). Panics if `i` is not a
    /// vehicle index.
    pub fn uses_virtual_leader(&self, i: usize) -> bool {
        assert!(i < self.vehicles(), "no vehicle V{i}");
        self.extended && self.matrix[(i, 0)] == 1
    }

    /// Every row as a compact 0/1 string, top to bottom (`"10110"`).
    pub fn rows(&self) -> Vec<String> {
        self.matrix
            .row_iter()
            .map(|row| {
                row.iter()
                    .map(|&b| if b == 1 { '1' } else { '0' })
                    .collect()
            })
            .collect()
    }

    /// True iff no vehicle uses data from a vehicle behind it (`C[i][j] = 0` for all
    /// vehicles j > i). The virtual leader of C′ counts as ahead of every vehicle.
    pub fn is_lower_triangular(&self) -> bool {
        let n = self.vehicles();
        (0..n).all(|i| (i + 1..n).all(|j| !self.uses(i, j)))
    }

    fn column_labels(&self) -> Vec<String> {
        let vehicles = (0..self.vehicles()).map(|j| format!("V{j}"));
        if self.extended {
            std::iter::once("VL".to_owned()).chain(vehicles).collect()
        } else {
            vehicles.collect()
        }
    }

    /// CSV with a header: `vehicle,controller,[VL,]V0,V1,…`, then one row per vehicle,
    /// e.g. `V1,P,1,1,0,0,0` (`VL` is C′'s virtual-leader column).
    pub fn to_csv(&self) -> String {
        let mut out = String::from("vehicle,controller");
        for label in self.column_labels() {
            out.push(',');
            out.push_str(&label);
        }
        out.push('\n');
        for (i, row) in self.matrix.row_iter().enumerate() {
            out.push_str(&format!("V{i},{}", self.config.kind(i).letter()));
            for b in row.iter() {
                out.push_str(&format!(",{b}"));
            }
            out.push('\n');
        }
        out
    }
}

/// A header naming the matrix, configuration and election rule, a line of column labels
/// (`VL` the virtual leader), then one labelled row per vehicle:
///
/// ```text
/// C of -PPPP (election on)
///        V0 V1 V2 V3 V4
/// V0 -    1  0  0  0  0
/// V1 P    1  1  0  0  0
/// ```
impl fmt::Display for ConnectivityMatrix {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let width = format!("V{}", self.vehicles().saturating_sub(1)).len();
        let row_label = |i: usize| format!("V{i}");
        writeln!(
            f,
            "{} of {} (election {})",
            if self.extended { "C'" } else { "C" },
            self.config,
            if self.election { "on" } else { "off" }
        )?;
        write!(f, "{:width$}  ", "")?;
        for label in self.column_labels() {
            write!(f, " {label:>width$}")?;
        }
        for (i, row) in self.matrix.row_iter().enumerate() {
            writeln!(f)?;
            write!(
                f,
                "{:<width$} {}",
                row_label(i),
                self.config.kind(i).letter()
            )?;
            for b in row.iter() {
                write!(f, " {b:>width$}")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::{parse_alphabet, AllConfigurations};
    use crate::ControllerKind;

    fn c(config: &str) -> ConnectivityMatrix {
        connectivity(&config.parse().unwrap(), true)
    }

    fn c_ext(config: &str) -> ConnectivityMatrix {
        extended_connectivity(&config.parse().unwrap(), true)
    }

    #[test]
    fn spec_vector_pppp() {
        let m = c("-PPPP");
        assert_eq!(m.rows(), ["10000", "11000", "11100", "10110", "10011"]);
        assert_eq!(m.matrix().shape(), (5, 5));
    }

    #[test]
    fn spec_vector_ggpp() {
        assert_eq!(
            c("-GGPP").rows(),
            ["10000", "11100", "11110", "00110", "00111"]
        );
    }

    #[test]
    fn spec_vector_extended_ggggg() {
        let m = c_ext("GGGGG");
        assert_eq!(m.rows(), ["111000", "111100", "101110", "100111", "100011"]);
        assert_eq!(m.matrix().shape(), (5, 6));
        assert!((0..5).all(|i| m.uses_virtual_leader(i)));
    }

    #[test]
    fn spec_vector_extended_ggpppl() {
        assert_eq!(
            c_ext("GGPPPL").rows(),
            ["1110000", "1111000", "0011000", "0011100", "0010110", "0000011"]
        );
    }

    #[test]
    fn extended_is_c_plus_virtual_column() {
        for config in ["-PPPP", "-GGPP", "GGGGG", "GGPPPL", "-PGGP", "-ALPG"] {
            for election in [true, false] {
                let cfg: Configuration = config.parse().unwrap();
                let plain = connectivity(&cfg, election);
                let ext = extended_connectivity(&cfg, election);
                assert_eq!(ext.matrix().columns(1, cfg.len()), *plain.matrix());
                assert_eq!(ext.is_lower_triangular(), plain.is_lower_triangular());
            }
        }
        // with an independent V0 nobody needs an external reference
        assert!(c_ext("-GGPP").matrix().column(0).iter().all(|&b| b == 0));
    }

    #[test]
    fn without_election_everyone_listens_to_v0() {
        let m = connectivity(&"-PLPP".parse().unwrap(), false);
        assert_eq!(m.rows(), ["10000", "11000", "01100", "10110", "10011"]);
        let m = c("-PLPP");
        assert_eq!(m.rows(), ["10000", "11000", "01100", "00110", "00111"]);
    }

    #[test]
    fn v0_uses_only_itself_and_acc_its_predecessor() {
        let m = c("-AAA");
        assert_eq!(m.rows(), ["1000", "1100", "0110", "0011"]);
    }

    #[test]
    fn unidirectional_laws_are_lower_triangular() {
        let alphabet = [
            ControllerKind::Acc,
            ControllerKind::Ploeg,
            ControllerKind::Path,
        ];
        for n in 2..=6 {
            for cfg in AllConfigurations::new(n, &alphabet) {
                for election in [true, false] {
                    assert!(connectivity(&cfg, election).is_lower_triangular(), "{cfg}");
                    assert!(extended_connectivity(&cfg, election).is_lower_triangular());
                }
            }
        }
    }

    #[test]
    fn a_gsbl_with_a_follower_breaks_lower_triangularity() {
        let plg = parse_alphabet("PLG").unwrap();
        for n in 2..=6 {
            for cfg in AllConfigurations::new(n, &plg) {
                let gsbl_with_follower = cfg.kinds()[..n - 1].contains(&ControllerKind::Gsbl);
                for election in [true, false] {
                    assert_eq!(
                        connectivity(&cfg, election).is_lower_triangular(),
                        !gsbl_with_follower,
                        "{cfg}"
                    );
                }
            }
        }
    }

    #[test]
    fn csv_and_display() {
        let m = c_ext("GGPPPL");
        let csv = m.to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "vehicle,controller,VL,V0,V1,V2,V3,V4,V5");
        assert_eq!(lines[1], "V0,G,1,1,1,0,0,0,0");
        assert_eq!(lines[6], "V5,L,0,0,0,0,0,1,1");
        assert_eq!(lines.len(), 7);
        let shown = c("-PPPP").to_string();
        let lines: Vec<&str> = shown.lines().collect();
        assert_eq!(lines[0], "C of -PPPP (election on)");
        assert_eq!(lines[1], "     V0 V1 V2 V3 V4");
        assert_eq!(lines[5], "V3 P  1  0  1  1  0");
    }
}
