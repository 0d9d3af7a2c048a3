//! Custom leader profiles: V0 follows a piecewise-linear speed profile read from a CSV of
//! time/speed points.
//!
//! ```text
//! time_s,speed_kmh        # or time_s,speed_mps
//! 0,100
//! 10,80                   # decelerate 20 km/h over 10 s
//! 20,80
//! 30,110
//! ```
//!
//! - Times are seconds from the manoeuvre start `start_s` (the platoon cruises at
//!   `cruise_speed_kmh` before), strictly increasing, the first ≥ 0; speeds finite and ≥ 0.
//!   Blank lines and `#` comments are skipped.
//! - **Tracking law** ([`vehicles::LeaderMode::ProfileSegment`]): on each segment V0
//!   commands the profile's acceleration (the segment's slope) plus a CC correction
//!   towards the interpolated set point, `u = slope + clamp(−k_p(v − v_ref(t)), −b, a)`;
//!   the command then goes through the usual bounds and first-order lag. Feed-forward
//!   keeps the lag from accumulating a tracking error; the CC term removes what the
//!   bounds or the lag leave. After the last point the speed is held.
//! - Errors name the line and the column of the offending field.
//!
//! ```
//! use mixplat::platoon::profile::LeaderProfile;
//! let p = LeaderProfile::parse_csv("time_s,speed_kmh\n0,36\n10,72\n", "p.csv")?;
//! assert_eq!(p.speed_at(5.0), 15.0); // m/s, halfway between 10 and 20
//! let e = LeaderProfile::parse_csv("time_s,speed_kmh\n0,36\n10,x\n", "p.csv").unwrap_err();
//! assert_eq!(e.to_string(), "p.csv:3:4: `speed_kmh`: `x` is not a number");
//! # Ok::<(), mixplat::platoon::profile::ProfileError>(())
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use vehicles::LeaderMode;

/// Why a profile was rejected.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProfileError {
    /// The file could not be read.
    #[error("cannot read `{path}`: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A bad header, field or point.
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        /// The file name as given.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column (in characters) of the field.
        column: usize,
        /// What is wrong.
        message: String,
    },
}

/// A piecewise-linear speed profile (see the module docs). Serialised as its list of
/// `[time_s, speed_mps]` points (deserialising checks them as [`LeaderProfile::from_points`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<(f64, f64)>", into = "Vec<(f64, f64)>")]
pub struct LeaderProfile {
    /// (time from the manoeuvre start \[s\], speed [m/s]), strictly increasing in time.
    points: Vec<(f64, f64)>,
}

impl LeaderProfile {
    /// A profile from (time \[s\], speed [m/s]) points; `None` if empty, not strictly
    /// increasing in time, negative or non-finite.
    pub fn from_points(points: Vec<(f64, f64)>) -> Option<Self> {
        let ok = !points.is_empty()
            && points
                .iter()
                .all(|&(t, v)| t.is_finite() && t >= 0.0 && v.is_finite() && v >= 0.0)
            && points.windows(2).all(|w| w[1].0 > w[0].0);
        ok.then_some(Self { points })
    }

    /// Reads a CSV file (see the module docs).
    pub fn load(path: &Path) -> Result<Self, ProfileError> {
        let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse_csv(&text, &path.display().to_string())
    }

    /// Parses the text of a CSV; `file` names it in errors.
    pub fn parse_csv(text: &str, file: &str) -> Result<Self, ProfileError> {
        let err = |line: usize, column: usize, message: String| ProfileError::Parse {
            file: file.to_owned(),
            line,
            column,
            message,
        };
        let mut scale = None;
        let mut unit = "";
        let mut points: Vec<(f64, f64)> = Vec::new();
        let mut last_line = 0;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            last_line = line;
            let content = raw.split('#').next().unwrap_or("");
            if content.trim().is_empty() {
                continue;
            }
            // fields with their 1-based start columns
            let mut fields = Vec::new();
            let mut col = 1;
            for f in content.split(',') {
                let lead = f.chars().take_while(|c| c.is_whitespace()).count();
                fields.push((f.trim(), col + lead));
                col += f.chars().count() + 1;
            }
            let Some(s) = scale else {
                if fields.len() != 2 || fields[0].0 != "time_s" {
                    return Err(err(
                        line,
                        1,
                        format!(
                            "expected the header `time_s,speed_kmh` or `time_s,speed_mps`, found \
                             `{}`",
                            content.trim()
                        ),
                    ));
                }
                scale = Some(match fields[1].0 {
                    "speed_kmh" => 1.0 / 3.6,
                    "speed_mps" => 1.0,
                    other => {
                        return Err(err(
                            line,
                            fields[1].1,
                            format!(
                                "unknown column `{other}`: expected `speed_kmh` or `speed_mps`"
                            ),
                        ))
                    }
                });
                unit = if fields[1].0 == "speed_kmh" {
                    "speed_kmh"
                } else {
                    "speed_mps"
                };
                continue;
            };
            if fields.len() != 2 {
                let column = fields.get(2).map_or(content.chars().count() + 1, |f| f.1);
                return Err(err(
                    line,
                    column,
                    format!("expected 2 fields (time_s,{unit}), found {}", fields.len()),
                ));
            }
            let number = |k: usize, name: &str| -> Result<f64, ProfileError> {
                let (f, c) = fields[k];
                let v: f64 = f
                    .parse()
                    .map_err(|_| err(line, c, format!("`{name}`: `{f}` is not a number")))?;
                if !v.is_finite() || v < 0.0 {
                    return Err(err(
                        line,
                        c,
                        format!("`{name}` = {f}: expected a finite value >= 0"),
                    ));
                }
                Ok(v)
            };
            let t = number(0, "time_s")?;
            let v = number(1, unit)? * s;
            if let Some(&(prev, _)) = points.last() {
                if t <= prev {
                    return Err(err(
                        line,
                        fields[0].1,
                        format!("`time_s` = {t} must be greater than the previous point's {prev}"),
                    ));
                }
            }
            points.push((t, v));
        }
        if points.is_empty() {
            return Err(err(
                last_line.max(1),
                1,
                "no points: give a header and at least one `time_s,speed` line".into(),
            ));
        }
        Ok(Self { points })
    }

    /// The (time \[s\], speed [m/s]) points.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// The interpolated speed [m/s] at `t` seconds from the manoeuvre start (held before
    /// the first and after the last point).
    pub fn speed_at(&self, t: f64) -> f64 {
        let p = &self.points;
        if t <= p[0].0 {
            return p[0].1;
        }
        for w in p.windows(2) {
            let ((t0, v0), (t1, v1)) = (w[0], w[1]);
            if t <= t1 {
                return v0 + (v1 - v0) * (t - t0) / (t1 - t0);
            }
        }
        p[p.len() - 1].1
    }

    /// V0's instructions: at `start_s + t_k` (absolute seconds), segment k of the profile
    /// ([`LeaderMode::ProfileSegment`]); the last point holds its speed.
    pub fn segments(&self, start_s: f64) -> Vec<(f64, LeaderMode)> {
        let p = &self.points;
        (0..p.len())
            .map(|k| {
                let (t, v) = p[k];
                let slope = p.get(k + 1).map_or(0.0, |&(t1, v1)| (v1 - v) / (t1 - t));
                (
                    start_s + t,
                    LeaderMode::ProfileSegment {
                        start_s: start_s + t,
                        speed: v,
                        slope,
                    },
                )
            })
            .collect()
    }

    /// Seconds from the manoeuvre start to the last point.
    pub fn duration_s(&self) -> f64 {
        self.points[self.points.len() - 1].0
    }
}

impl TryFrom<Vec<(f64, f64)>> for LeaderProfile {
    type Error = String;

    fn try_from(points: Vec<(f64, f64)>) -> Result<Self, String> {
        Self::from_points(points).ok_or_else(|| {
            "expected a non-empty list of [time_s, speed_mps] points, times >= 0 and strictly \
             increasing, speeds finite and >= 0"
                .to_owned()
        })
    }
}

impl From<LeaderProfile> for Vec<(f64, f64)> {
    fn from(p: LeaderProfile) -> Self {
        p.points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_line_and_column() {
        let e = |t: &str| {
            LeaderProfile::parse_csv(t, "f.csv")
                .unwrap_err()
                .to_string()
        };
        assert!(e("time,speed\n").starts_with("f.csv:1:1: expected the header"));
        assert!(e("time_s,speed\n").starts_with("f.csv:1:8: unknown column `speed`"));
        assert!(e("time_s,speed_mps\n0,1\n0,2\n").starts_with("f.csv:3:1: `time_s` = 0 must"));
        assert!(e("time_s,speed_mps\n0, -1\n").starts_with("f.csv:2:4: `speed_mps` = -1"));
        assert!(e("time_s,speed_mps\n0,1,2\n").starts_with("f.csv:2:5: expected 2 fields"));
        assert!(e("time_s,speed_mps\n# nothing\n").contains("no points"));
        assert!(e("time_s,speed_mps\nnan,1\n").starts_with("f.csv:2:1: `time_s` = nan"));
    }

    #[test]
    fn segments_interpolate_and_hold() {
        let p =
            LeaderProfile::parse_csv("time_s,speed_mps\n0,10\n10,20 # up\n\n20,20\n", "f").unwrap();
        assert_eq!(p.speed_at(-1.0), 10.0);
        assert_eq!(p.speed_at(15.0), 20.0);
        assert_eq!(p.speed_at(99.0), 20.0);
        let s = p.segments(5.0);
        assert_eq!(s.len(), 3);
        assert_eq!(
            s[0],
            (
                5.0,
                LeaderMode::ProfileSegment {
                    start_s: 5.0,
                    speed: 10.0,
                    slope: 1.0
                }
            )
        );
        assert!(matches!(s[2].1, LeaderMode::ProfileSegment { slope, .. } if slope == 0.0));
    }
}
