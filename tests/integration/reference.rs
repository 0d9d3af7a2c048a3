//! `docs/config-reference.md` against the loader: every key the parser accepts in every
//! table of every kind is documented (a key it names but refuses is not), every
//! documented key is accepted with its documented default (the one `validate --resolved`
//! writes), every documented range refuses the values just outside it, and a unit agrees
//! with the key's suffix.

use std::collections::BTreeSet;
use std::fs;
use std::path::Path;

use mixplat::config_file::{parse_str_with, ConfigFileError, Override, ScenarioFile};

/// One documented table: its `<!-- table: …; kinds: …; set: … -->` line and its rows.
#[derive(Debug)]
struct Section {
    /// The table's dotted path (empty: the top level).
    prefix: String,
    /// The kinds of file it belongs to.
    kinds: Vec<String>,
    /// The overrides that select it (`channel.loss.model=bernoulli`).
    set: Vec<String>,
    rows: Vec<Row>,
}

#[derive(Debug)]
struct Row {
    key: String,
    /// A backticked TOML value, else a description (not compared).
    default: Option<toml::Value>,
    unit: String,
    range: String,
}

fn reference() -> Vec<Section> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/config-reference.md");
    let text = fs::read_to_string(path).expect("docs/config-reference.md exists");
    let mut sections = Vec::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let Some(marker) = line
            .strip_prefix("<!-- table:")
            .and_then(|m| m.strip_suffix("-->"))
        else {
            continue;
        };
        let parts: Vec<&str> = marker.split(';').map(str::trim).collect();
        let field = |name: &str| {
            parts
                .iter()
                .find_map(|p| p.strip_prefix(name))
                .unwrap_or_else(|| panic!("`{line}`: no `{name}`"))
                .split_whitespace()
                .map(str::to_owned)
                .collect::<Vec<_>>()
        };
        let mut section = Section {
            prefix: parts[0].to_owned(),
            kinds: field("kinds:"),
            set: field("set:"),
            rows: Vec::new(),
        };
        // the table follows: a header, its rule, then rows until the first other line
        while lines.peek().is_some_and(|l| !l.starts_with('|')) {
            lines.next();
        }
        for row in lines.by_ref().take_while(|l| l.starts_with('|')) {
            let cells: Vec<&str> = row
                .trim()
                .trim_matches('|')
                .split('|')
                .map(str::trim)
                .collect();
            let Some(key) = cells[0].strip_prefix('`').and_then(|k| k.strip_suffix('`')) else {
                continue; // the header and its rule
            };
            let default = cells[1]
                .strip_prefix('`')
                .and_then(|d| d.strip_suffix('`'))
                .map(|d| {
                    let doc: toml::Table = toml::from_str(&format!("v = {d}"))
                        .unwrap_or_else(|e| panic!("`{key}`: default `{d}`: {e}"));
                    doc["v"].clone()
                });
            section.rows.push(Row {
                key: key.to_owned(),
                default,
                unit: cells[2].to_owned(),
                range: cells[3].to_owned(),
            });
        }
        assert!(!section.rows.is_empty(), "`{line}` has no rows");
        sections.push(section);
    }
    assert!(sections.len() > 20, "{} tables", sections.len());
    sections
}

fn overrides(set: &[String]) -> Vec<Override> {
    set.iter().map(|s| s.parse().unwrap()).collect()
}

/// A file of `kind` with nothing but its kind, and `set`.
fn load(kind: &str, set: &[Override]) -> Result<ScenarioFile, ConfigFileError> {
    parse_str_with(
        &format!("kind = \"{kind}\"\n"),
        &format!("{kind}.toml"),
        set,
    )
}

/// The resolved file of `kind` with `set`, as a table.
fn resolved(kind: &str, set: &[Override]) -> toml::Table {
    let file = load(kind, set).unwrap_or_else(|e| panic!("{kind} {set:?}: {e}"));
    toml::from_str(&file.to_toml().unwrap()).unwrap()
}

fn dotted(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_owned()
    } else {
        format!("{prefix}.{key}")
    }
}

fn table_at<'t>(root: &'t toml::Table, prefix: &str) -> Option<&'t toml::Table> {
    let mut table = root;
    for part in prefix.split('.').filter(|p| !p.is_empty()) {
        table = table.get(part)?.as_table()?;
    }
    Some(table)
}

/// The keys the parser names for the table at `prefix` (an unknown key's `valid_here`).
fn named_by_parser(kind: &str, set: &[Override], prefix: &str) -> Vec<String> {
    let mut probe = set.to_vec();
    probe.push(
        format!("{}=0", dotted(prefix, "zz_not_a_key"))
            .parse()
            .unwrap(),
    );
    match load(kind, &probe) {
        Err(ConfigFileError::UnknownKey { valid_here, .. }) => valid_here.into_vec(),
        other => panic!("{kind} [{prefix}]: the probe key is not refused as unknown: {other:?}"),
    }
}

#[test]
fn every_key_the_parser_accepts_is_documented_with_its_default() {
    let sections = reference();
    let mut problems = Vec::new();
    for s in &sections {
        let documented: BTreeSet<&str> = s.rows.iter().map(|r| r.key.as_str()).collect();
        assert_eq!(
            documented.len(),
            s.rows.len(),
            "[{}]: a key twice",
            s.prefix
        );
        for kind in &s.kinds {
            let set = overrides(&s.set);
            let root = resolved(kind, &set);
            let table = table_at(&root, &s.prefix)
                .unwrap_or_else(|| panic!("{kind}: no table [{}] in\n{root}", s.prefix));
            // every key of the resolved file, with its value as the default
            for (key, value) in table.iter().filter(|(_, v)| !v.is_table()) {
                match s.rows.iter().find(|r| r.key == *key) {
                    None => {
                        problems.push(format!("{kind} [{}] `{key}` is not documented", s.prefix))
                    }
                    Some(Row {
                        default: Some(d), ..
                    }) if d != value => problems.push(format!(
                        "{kind} [{}] `{key}`: documented default {d}, the loader's {value}",
                        s.prefix
                    )),
                    Some(_) => {}
                }
            }
            // every key the parser names: documented, a table, or refused when given
            let named = named_by_parser(kind, &set, &s.prefix);
            // the tables below this one that the reference documents for this kind
            let subtables: BTreeSet<String> = sections
                .iter()
                .filter(|t| t.kinds.contains(kind))
                .filter_map(|t| {
                    let rest = if s.prefix.is_empty() {
                        Some(t.prefix.as_str())
                    } else {
                        t.prefix.strip_prefix(&format!("{}.", s.prefix))
                    }?;
                    rest.split('.')
                        .next()
                        .filter(|c| !c.is_empty())
                        .map(str::to_owned)
                })
                .collect();
            for name in &named {
                if documented.contains(name.as_str())
                    || table.get(name).is_some_and(toml::Value::is_table)
                    || subtables.contains(name)
                {
                    continue;
                }
                let full = dotted(&s.prefix, name);
                let mut given = set.clone();
                given.push(format!("{full}=0").parse().unwrap());
                // refused: unknown here (pointing elsewhere), or a key of another kind
                // (a campaign's `scenario`), whatever its value
                let refused = |e: &ConfigFileError| match e {
                    ConfigFileError::UnknownKey { key, .. } => *key == full,
                    ConfigFileError::InvalidValue { key, message, .. } => {
                        *key == full && !message.contains("invalid type")
                    }
                    _ => false,
                };
                match load(kind, &given) {
                    Err(e) if refused(&e) => {}
                    _ => problems.push(format!(
                        "{kind}: the parser accepts `{full}`, which the reference does not \
                         document"
                    )),
                }
            }
            // every documented key is accepted
            for row in &s.rows {
                if !table.contains_key(&row.key) && !named.contains(&row.key) {
                    problems.push(format!(
                        "{kind} [{}] `{}` is documented but not a key of the table (the \
                         parser names {named:?})",
                        s.prefix, row.key
                    ));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn every_table_of_every_kind_is_documented() {
    let sections = reference();
    // every kind a file may have, as the parser lists them
    let e = load("zz_not_a_kind", &[]).unwrap_err().to_string();
    let kinds: Vec<String> = e
        .split("expected one of ")
        .nth(1)
        .unwrap_or_else(|| panic!("{e}"))
        .split(", ")
        .map(|k| {
            k.trim_matches(|c| c == '`' || c == '"' || c == ')')
                .to_owned()
        })
        .collect();
    assert!(kinds.len() >= 10, "{kinds:?}");
    for kind in &kinds {
        // every table holding keys (`[channel]` holds only tables)
        fn tables(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
            if t.is_empty() || t.values().any(|v| !v.is_table()) {
                out.push(prefix.to_owned());
            }
            for (k, v) in t {
                if let Some(sub) = v.as_table() {
                    tables(&dotted(prefix, k), sub, out);
                }
            }
        }
        let mut found = Vec::new();
        tables("", &resolved(kind, &[]), &mut found);
        for prefix in found {
            assert!(
                sections
                    .iter()
                    .any(|s| s.prefix == prefix && s.kinds.contains(kind)),
                "{kind}: table [{prefix}] is not documented"
            );
        }
    }
}

/// `> a`, `≥ a`, `[a, b]`, `(a, b]`: the values just outside.
fn outside(range: &str) -> Vec<String> {
    let number = |s: &str| s.trim().parse::<f64>().ok();
    if let Some(a) = range.strip_prefix("> ").and_then(number) {
        return vec![format!("{a:?}")];
    }
    if let Some(a) = range.strip_prefix("≥ ").and_then(number) {
        return vec![format!("{:?}", a - 1.0)];
    }
    let interval = range
        .strip_prefix(['[', '('])
        .and_then(|r| r.strip_suffix([']', ')']))
        .and_then(|r| r.split_once(", "));
    if let Some((a, b)) = interval {
        if let (Some(a), Some(b)) = (number(a), number(b)) {
            let below = if range.starts_with('(') { a } else { a - 1.0 };
            let above = if range.ends_with(')') { b } else { b + 1.0 };
            return vec![format!("{below:?}"), format!("{above:?}")];
        }
    }
    Vec::new()
}

#[test]
fn documented_ranges_refuse_the_values_outside() {
    let mut checked = 0;
    let mut problems = Vec::new();
    for s in reference() {
        let kind = &s.kinds[0];
        for row in &s.rows {
            for value in outside(&row.range) {
                let full = dotted(&s.prefix, &row.key);
                let mut set = overrides(&s.set);
                set.push(format!("{full}={value}").parse().unwrap());
                match load(kind, &set) {
                    Ok(_) => problems.push(format!(
                        "{kind}: `{full} = {value}` is accepted, outside {}",
                        row.range
                    )),
                    Err(e) if !e.to_string().contains(&format!("`{full}`")) => {
                        problems.push(format!("{kind} `{full} = {value}`: {e}"))
                    }
                    Err(_) => {}
                }
                checked += 1;
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(checked > 100, "{checked} values checked");
}

#[test]
fn units_agree_with_the_key_names() {
    for s in reference() {
        for row in &s.rows {
            for (suffix, unit) in [
                ("_kmh", "km/h"),
                ("_mps", "m/s"),
                ("_per_km", "veh/km"),
                ("_hz", "Hz"),
                ("_s", "s"),
                ("_m", "m"),
            ] {
                if row.key.ends_with(suffix) {
                    assert_eq!(row.unit, unit, "[{}] `{}`", s.prefix, row.key);
                    break;
                }
            }
        }
    }
}
