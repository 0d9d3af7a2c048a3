//! Overrides of a file's keys from outside the file: `mixplat run|sweep|validate FILE
//! --set key=value` on the command line, `set={...}` in Python.
//!
//! An override names a key by its dotted path (`warmup_s`, `lane_change.model`,
//! `channel.loss.p`) and gives it a TOML value (`30`, `[1]`, `"mobil"`, `{ p = 0.1 }`).
//! A value that is not valid TOML is taken as a string, so `model=mobil` means
//! `model = "mobil"` (write `name='"1"'` for the string `"1"`; `seed=1` is the number).
//!
//! Overrides are applied to the parsed document before anything is validated, in the
//! order given (a later one wins): the value at the path replaces whatever the file has
//! there (a table too), the tables on the way are created if the file has none. The
//! result is then read exactly as a file would be, so an override is checked like a
//! key of the file, with the same messages and the same "did you mean"; a problem in an
//! override names it (`ring.toml: --set warmup_s=x: …`) instead of a line of the file.
//!
//! ```
//! use mixplat::config_file::{parse_str_with, Override, ScenarioFile};
//!
//! let text = "kind = \"ring\"\nlength_m = 1000\nwarmup_s = 300\n";
//! let set = ["warmup_s=30".parse::<Override>()?, "lane_change.model=mobil".parse()?];
//! let ScenarioFile::Ring(ring) = parse_str_with(text, "r.toml", &set)? else {
//!     panic!("a ring file")
//! };
//! assert_eq!(ring.campaign.base.warmup_s, 30.0);
//!
//! let typo = ["warmup=30".parse::<Override>()?];
//! let e = parse_str_with(text, "r.toml", &typo).unwrap_err();
//! assert_eq!(
//!     e.to_string(),
//!     "r.toml: --set warmup=30: unknown key `warmup` (did you mean `warmup_s`?)"
//! );
//! # Ok::<(), mixplat::config_file::ConfigFileError>(())
//! ```

use std::fmt;
use std::ops::Range;
use std::str::FromStr;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::config_file::ConfigFileError;

/// One override: a dotted key path and a TOML value (see the module docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// The dotted path, e.g. `lane_change.model`.
    key: String,
    /// The value as TOML text (a bare word already quoted).
    value: String,
    /// How the user gave it, named in errors (`--set warmup_s=30`).
    given_as: String,
}

impl Override {
    /// `key=value` as `--set` takes it (spaces around both are ignored); errors name
    /// it as `--set key=value`.
    pub fn parse_argument(argument: &str) -> Result<Self, ConfigFileError> {
        let given_as = format!("--set {argument}");
        let Some((key, value)) = argument.split_once('=') else {
            return Err(ConfigFileError::Override {
                given_as,
                message: "expected KEY=VALUE, e.g. `warmup_s=30` or `lane_change.model=mobil`"
                    .into(),
            });
        };
        let value = value.trim();
        let text = if DeValue::parse(value).is_ok() {
            value.to_owned()
        } else {
            // not a TOML value: the word itself, as a string
            toml::Value::String(value.to_owned()).to_string()
        };
        Self::checked(key.trim(), text, given_as)
    }

    /// The value `value` at the dotted `key` (how Python's `set=` gives one); `given_as`
    /// names it in errors.
    pub fn new(
        key: &str,
        value: &toml::Value,
        given_as: impl Into<String>,
    ) -> Result<Self, ConfigFileError> {
        Self::checked(key, value.to_string(), given_as.into())
    }

    fn checked(key: &str, value: String, given_as: String) -> Result<Self, ConfigFileError> {
        let bare = |s: &str| {
            !s.is_empty()
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if !key.split('.').all(bare) {
            return Err(ConfigFileError::Override {
                given_as,
                message: format!(
                    "`{key}` is not a dotted key path (names of letters, digits, `_` and `-` \
                     joined by `.`, e.g. `channel.loss.p`)"
                ),
            });
        }
        Ok(Self {
            key: key.to_owned(),
            value,
            given_as,
        })
    }

    /// The dotted key path.
    pub fn key(&self) -> &str {
        &self.key
    }

    /// How it was given (`--set warmup_s=30`).
    pub fn given_as(&self) -> &str {
        &self.given_as
    }

    /// The line `key = value` it reads as.
    fn line(&self) -> String {
        format!("{} = {}\n", self.key, self.value)
    }
}

impl FromStr for Override {
    type Err = ConfigFileError;

    fn from_str(argument: &str) -> Result<Self, ConfigFileError> {
        Self::parse_argument(argument)
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.value)
    }
}

/// Where the overrides of one reading sit: each one's text is placed after the file's
/// (at byte offsets past its end), so that the spans of its keys and values tell a
/// problem in an override from one in the file.
pub(crate) struct Placed<'o> {
    /// Each override and the byte range of its line.
    lines: Vec<(&'o Override, Range<usize>)>,
}

impl<'o> Placed<'o> {
    /// The overrides placed after a file of `file_len` bytes.
    pub fn new(file_len: usize, overrides: &'o [Override]) -> Self {
        let mut start = file_len + 1;
        let lines = overrides
            .iter()
            .map(|o| {
                let end = start + o.line().len();
                let range = start..end;
                start = end;
                (o, range)
            })
            .collect();
        Self { lines }
    }

    /// Each override's text padded with spaces to its place, for [`apply`].
    pub fn padded(&self) -> Vec<String> {
        self.lines
            .iter()
            .map(|(o, range)| format!("{}{}", " ".repeat(range.start), o.line()))
            .collect()
    }

    /// The override whose text holds byte `offset`, if any.
    pub fn at(&self, offset: usize) -> Option<&'o Override> {
        self.lines
            .iter()
            .find(|(_, range)| range.contains(&offset))
            .map(|(o, _)| *o)
    }

    /// The overrides, in order.
    pub fn overrides(&self) -> impl Iterator<Item = &'o Override> + '_ {
        self.lines.iter().map(|(o, _)| *o)
    }
}

/// Applies `o` (its text `padded`, from [`Placed::padded`]) to the document `root`.
pub(crate) fn apply<'i>(
    root: &mut DeTable<'i>,
    o: &Override,
    padded: &'i str,
) -> Result<(), ConfigFileError> {
    let syntax = |e: toml::de::Error| ConfigFileError::Override {
        given_as: o.given_as.clone(),
        message: format!("not a TOML value: {}", e.message().trim()),
    };
    let mut parsed = DeTable::parse(padded).map_err(syntax)?.into_inner();
    // `a.b.c = v` parses as nested tables holding one entry each
    let segments: Vec<&str> = o.key.split('.').collect();
    let mut path = Vec::with_capacity(segments.len());
    let mut leaf = None;
    for (i, segment) in segments.iter().enumerate() {
        let Some((key, value)) = parsed.remove_entry(*segment) else {
            break;
        };
        if i + 1 == segments.len() {
            leaf = Some((key, value));
            break;
        }
        path.push(key);
        parsed = match value.into_inner() {
            DeValue::Table(t) => t,
            _ => break,
        };
    }
    let Some((key, value)) = leaf else {
        return Err(ConfigFileError::Override {
            given_as: o.given_as.clone(),
            message: format!("`{}` does not read as a key", o.key),
        });
    };
    let mut table = root;
    for (depth, segment) in path.into_iter().enumerate() {
        let name = segment.get_ref().to_string();
        if !table.contains_key(name.as_str()) {
            let span = segment.span();
            table.insert(segment, Spanned::new(span, DeValue::Table(DeTable::new())));
        }
        match table.get_mut(name.as_str()).map(Spanned::get_mut) {
            Some(DeValue::Table(t)) => table = t,
            _ => {
                let prefix = segments[..=depth].join(".");
                return Err(ConfigFileError::Override {
                    given_as: o.given_as.clone(),
                    message: format!(
                        "`{prefix}` is a value in the file, not a table: `{}` cannot be set \
                         (set `{prefix}` itself)",
                        o.key
                    ),
                });
            }
        }
    }
    // the key takes the override's place too, so that a problem with it names the override
    table.remove(key.get_ref().as_ref());
    table.insert(key, value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config_file::{parse_str, parse_str_with, ScenarioFile};

    const BRAKING: &str = "kind = \"braking\"\nconfigs = [\"-PL\"]\nseed = 3\n\
                           [channel.loss]\nmodel = \"gilbert_elliott\"\np_good_to_bad = 0.05\n";

    fn with(arguments: &[&str]) -> Result<ScenarioFile, ConfigFileError> {
        let set: Vec<Override> = arguments.iter().map(|a| a.parse().unwrap()).collect();
        parse_str_with(BRAKING, "b.toml", &set)
    }

    fn same_as(edited: &str) -> ScenarioFile {
        parse_str(edited, "b.toml").unwrap()
    }

    /// The value replaces what the file has at the path (a later override wins); the
    /// tables on the way are made.
    #[test]
    fn an_override_replaces_the_value_at_its_path() {
        assert_eq!(
            with(&["seed=4", "seed = 5"]).unwrap(),
            same_as(&BRAKING.replace("seed = 3", "seed = 5"))
        );
        // a table value replaces the file's table: no gilbert_elliott key is left over
        let bernoulli = "channel.loss={ model = \"bernoulli\", loss = 0.1 }";
        assert_eq!(
            with(&[bernoulli]).unwrap(),
            same_as(&BRAKING.replace(
                "model = \"gilbert_elliott\"\np_good_to_bad = 0.05",
                "model = \"bernoulli\"\nloss = 0.1"
            ))
        );
        // a key of a table the file does not have
        assert_eq!(
            with(&["controllers.acc.headway_s=1.4"]).unwrap(),
            same_as(&format!("{BRAKING}[controllers.acc]\nheadway_s = 1.4\n"))
        );
    }

    /// A value that is not TOML is a string; a quoted one is a string too.
    #[test]
    fn a_bare_word_is_a_string() {
        let name = |args: &[&str]| match with(args).unwrap() {
            ScenarioFile::Experiment(e) => e.name,
            other => panic!("{other:?}"),
        };
        assert_eq!(name(&["name=my-run"]), "my-run");
        assert_eq!(name(&["name=\"quoted\""]), "quoted");
        assert_eq!(name(&["name='7'"]), "7");
        // a number stays a number: a name must be a string
        let e = with(&["name=7"]).unwrap_err().to_string();
        assert!(
            e.starts_with("b.toml: --set name=7: `name`: invalid type"),
            "{e}"
        );
        assert_eq!(
            with(&[
                "channel.loss.model=bernoulli",
                "channel.loss.p_good_to_bad=0"
            ])
            .unwrap_err()
            .to_string(),
            "b.toml: --set channel.loss.p_good_to_bad=0: unknown key \
             `channel.loss.p_good_to_bad` (keys of this table: `model`, `loss`)"
        );
    }

    /// Python's values: a TOML value of any shape reads back as itself.
    #[test]
    fn a_toml_value_of_any_shape_is_an_override() {
        let mut table = toml::Table::new();
        table.insert("model".into(), toml::Value::String("bernoulli".into()));
        table.insert("loss".into(), toml::Value::Float(0.25));
        let o = Override::new("channel.loss", &toml::Value::Table(table), "set[loss]").unwrap();
        let ScenarioFile::Experiment(e) = parse_str_with(BRAKING, "b.toml", &[o]).unwrap() else {
            panic!("an experiment");
        };
        assert_eq!(
            e.setup.channel.loss,
            net_models::LossSpec::Bernoulli(net_models::BernoulliParams { loss: 0.25 })
        );
        let list = toml::Value::Array(vec![toml::Value::String("-LP".into())]);
        let o = Override::new("configs", &list, "set[configs]").unwrap();
        let ScenarioFile::Experiment(e) = parse_str_with(BRAKING, "b.toml", &[o]).unwrap() else {
            panic!("an experiment");
        };
        assert_eq!(e.configs[0].to_string(), "-LP");
        assert!(Override::new("a..b", &list, "set[a..b]").is_err());
    }
}
