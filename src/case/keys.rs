//! The key schema: every key a case file may hold, section by section, with its TOML kind.
//!
//! A parsed `toml::Table` is walked against it before serde sees the text, so that a misspelt
//! key gets a "did you mean" and a value of the wrong type names its dotted field. The same
//! table orders the keys when a case is written back out ([`super::to_toml`]).
//!
//! It must list exactly the fields of `schema.rs`; `tests/case_input.rs` checks that every
//! serialized key is listed and every listed key is serialized.

use super::CaseError;
use toml::{Table, Value};

/// What TOML value a key takes.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Kind {
    /// A float; a TOML integer is accepted too (`mass_kg = 400`).
    Float,
    /// A non-negative integer (`usize` in the schema).
    UInt,
    Bool,
    Str,
    /// An array of floats, of exactly this length when given.
    Floats(Option<usize>),
    /// An array of `[x, y, z]` points.
    Points,
    /// A table (`[hub]`).
    Table(&'static [Key]),
    /// An array of tables (`[[jam]]`).
    Tables(&'static [Key]),
}

/// One key of a section.
#[derive(Debug)]
pub(crate) struct Key {
    pub name: &'static str,
    pub kind: Kind,
    /// Absent means an error (otherwise serde supplies the default).
    pub required: bool,
}

const fn req(name: &'static str, kind: Kind) -> Key {
    Key {
        name,
        kind,
        required: true,
    }
}

const fn opt(name: &'static str, kind: Kind) -> Key {
    Key {
        name,
        kind,
        required: false,
    }
}

const HUB: &[Key] = &[
    req("mass_kg", Kind::Float),
    req("radius_m", Kind::Float),
    req("height_m", Kind::Float),
];

const ORBIT: &[Key] = &[
    req("radius_au", Kind::Float),
    req("mu_sun_m3ps2", Kind::Float),
    opt("gravity", Kind::Bool),
];

const SPIN: &[Key] = &[
    req("rate_degps", Kind::Floats(Some(3))),
    req("kp", Kind::Float),
    req("kd", Kind::Float),
    opt("control", Kind::Bool),
];

const TETHER: &[Key] = &[
    req("count", Kind::UInt),
    req("anchors_m", Kind::Points),
    req("density_kgpm3", Kind::Float),
    req("diameter_m", Kind::Float),
    req("youngs_modulus_pa", Kind::Float),
    req("initial_length_m", Kind::Float),
    req("remote_unit_mass_kg", Kind::Float),
    opt("initial_alpha_deg", Kind::Floats(None)),
    opt("initial_beta_deg", Kind::Floats(None)),
    opt("initial_elements", Kind::UInt),
    opt("prestretch", Kind::Bool),
    opt("axial_damping", Kind::Float),
];

const DEPLOYMENT: &[Key] = &[
    req("speed_mps", Kind::Float),
    req("split", Kind::Bool),
    req("element_length_m", Kind::Float),
    req("max_element_ratio", Kind::Float),
];

const THRUST: &[Key] = &[req("force_n", Kind::Float)];

const INTEGRATOR: &[Key] = &[
    req("dt_s", Kind::Float),
    req("t_end_s", Kind::Float),
    req("tolerance", Kind::Float),
    req("max_iterations", Kind::UInt),
    opt("linear_solver", Kind::Str),
];

const OUTPUT: &[Key] = &[
    req("interval_s", Kind::Float),
    opt("checkpoint_interval_s", Kind::Float),
    opt("vtk_interval_s", Kind::Float),
    opt("vtk_frame", Kind::Str),
    opt("geometry_interval_s", Kind::Float),
];

const JAM: &[Key] = &[req("tether", Kind::UInt), req("time_s", Kind::Float)];

/// The top level of a case file, in the order a case is written out.
pub(crate) const ROOT: &[Key] = &[
    req("name", Kind::Str),
    opt("description", Kind::Str),
    req("hub", Kind::Table(HUB)),
    req("orbit", Kind::Table(ORBIT)),
    req("spin", Kind::Table(SPIN)),
    req("tether", Kind::Table(TETHER)),
    req("deployment", Kind::Table(DEPLOYMENT)),
    opt("thrust", Kind::Table(THRUST)),
    req("integrator", Kind::Table(INTEGRATOR)),
    req("output", Kind::Table(OUTPUT)),
    opt("jam", Kind::Tables(JAM)),
];

/// The keys of a section by its name (`""` for the top level, `"jam"` for a `[[jam]]` entry).
pub(crate) fn section_keys(section: &str) -> Option<&'static [Key]> {
    if section.is_empty() {
        return Some(ROOT);
    }
    ROOT.iter()
        .find(|k| k.name == section)
        .and_then(|k| match k.kind {
            Kind::Table(sub) | Kind::Tables(sub) => Some(sub),
            _ => None,
        })
}

/// Where a key of a section is, for messages: "at the top level", "in [tether]", "in [[jam]]".
pub(crate) fn section_label(section: &str) -> String {
    let is_array = ROOT
        .iter()
        .any(|k| k.name == section && matches!(k.kind, Kind::Tables(_)));
    if section.is_empty() {
        "at the top level".to_string()
    } else if is_array {
        format!("in [[{section}]]")
    } else {
        format!("in [{section}]")
    }
}

/// The keys allowed in a section, comma-separated, for messages.
pub(crate) fn allowed_keys(section: &str) -> String {
    section_keys(section)
        .map(|keys| keys.iter().map(|k| k.name).collect::<Vec<_>>().join(", "))
        .unwrap_or_default()
}

/// Words for what a kind of key takes.
pub(crate) fn describe(kind: Kind) -> String {
    match kind {
        Kind::Float => "a number".into(),
        Kind::UInt => "a non-negative integer".into(),
        Kind::Bool => "true or false".into(),
        Kind::Str => "a string".into(),
        Kind::Floats(Some(n)) => format!("an array of {n} numbers"),
        Kind::Floats(None) => "an array of numbers".into(),
        Kind::Points => "an array of [x, y, z] points".into(),
        Kind::Table(_) => "a table".into(),
        Kind::Tables(_) => "an array of tables".into(),
    }
}

/// Every dotted path a `--set` may name: the sections, their keys, and the top-level keys.
pub(crate) fn settable_paths() -> Vec<String> {
    let mut paths = Vec::new();
    for key in ROOT {
        paths.push(key.name.to_string());
        if let Kind::Table(sub) = key.kind {
            paths.extend(sub.iter().map(|k| format!("{}.{}", key.name, k.name)));
        }
    }
    paths
}

/// Checks a parsed case tree against the key schema: unknown keys anywhere first (they are the
/// likelier cause of any missing key), then missing keys and types.
pub(crate) fn check_tree(root: &Table) -> Result<(), CaseError> {
    unknown_keys(root, ROOT, "")?;
    check_table(root, ROOT, "")
}

fn unknown_keys(table: &Table, keys: &'static [Key], section: &str) -> Result<(), CaseError> {
    for (name, value) in table {
        let Some(key) = keys.iter().find(|k| k.name == name) else {
            return Err(CaseError::UnknownKey {
                key: name.clone(),
                section: section.to_string(),
                suggestion: suggest(name, keys.iter().map(|k| k.name)),
            });
        };
        match (key.kind, value) {
            (Kind::Table(sub), Value::Table(inner)) => unknown_keys(inner, sub, key.name)?,
            (Kind::Tables(sub), Value::Array(items)) => {
                for item in items {
                    if let Value::Table(inner) = item {
                        unknown_keys(inner, sub, key.name)?;
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    }
}

fn check_table(table: &Table, keys: &'static [Key], prefix: &str) -> Result<(), CaseError> {
    for key in keys {
        let field = join(prefix, key.name);
        match table.get(key.name) {
            Some(value) => check_value(value, key.kind, &field)?,
            None if key.required => {
                let message = match key.kind {
                    Kind::Table(_) => format!("missing; the case needs a [{field}] table"),
                    kind => format!("missing; this key is required ({})", describe(kind)),
                };
                return Err(CaseError::Invalid { field, message });
            }
            None => {}
        }
    }
    Ok(())
}

fn check_value(value: &Value, kind: Kind, field: &str) -> Result<(), CaseError> {
    let wrong = || CaseError::Invalid {
        field: field.to_string(),
        message: format!(
            "expected {}, found {} {}",
            describe(kind),
            value.type_str(),
            short(value)
        ),
    };
    match (kind, value) {
        (Kind::Float, Value::Float(_) | Value::Integer(_)) => Ok(()),
        (Kind::UInt, Value::Integer(i)) if *i >= 0 => Ok(()),
        (Kind::Bool, Value::Boolean(_)) | (Kind::Str, Value::String(_)) => Ok(()),
        (Kind::Floats(len), Value::Array(items)) => {
            if let Some(n) = len
                && items.len() != n
            {
                return Err(CaseError::Invalid {
                    field: field.to_string(),
                    message: format!(
                        "expected an array of {n} numbers, found {} element(s)",
                        items.len()
                    ),
                });
            }
            for (i, item) in items.iter().enumerate() {
                check_value(item, Kind::Float, &format!("{field}[{i}]"))?;
            }
            Ok(())
        }
        (Kind::Points, Value::Array(items)) => {
            for (i, item) in items.iter().enumerate() {
                check_value(item, Kind::Floats(Some(3)), &format!("{field}[{i}]"))?;
            }
            Ok(())
        }
        (Kind::Table(sub), Value::Table(inner)) => check_table(inner, sub, field),
        (Kind::Tables(sub), Value::Array(items)) => {
            for (i, item) in items.iter().enumerate() {
                let entry = format!("{field}[{i}]");
                match item {
                    Value::Table(inner) => check_table(inner, sub, &entry)?,
                    other => {
                        return Err(CaseError::Invalid {
                            field: entry,
                            message: format!(
                                "expected a table, found {} {}",
                                other.type_str(),
                                short(other)
                            ),
                        });
                    }
                }
            }
            Ok(())
        }
        _ => Err(wrong()),
    }
}

/// A value for a message, cut to a readable length.
fn short(value: &Value) -> String {
    let text = super::write::inline(value);
    if text.chars().count() > 40 {
        format!("{}...", text.chars().take(37).collect::<String>())
    } else {
        text
    }
}

/// The candidate closest to `word`: one that is `word` plus a suffix (`mass` -> `mass_kg`), else
/// the nearest by edit distance if that is at most a third of the word (at least 2).
pub(crate) fn suggest<'a>(word: &str, candidates: impl Iterator<Item = &'a str>) -> Option<String> {
    let lower = word.to_ascii_lowercase();
    let candidates: Vec<&str> = candidates.collect();
    if let Some(c) = candidates
        .iter()
        .filter(|c| !lower.is_empty() && c.starts_with(&lower))
        .min_by_key(|c| c.len())
    {
        return Some(c.to_string());
    }
    let limit = (word.chars().count() / 3).max(2);
    candidates
        .iter()
        .map(|c| (levenshtein(&lower, c), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c.to_string())
}

/// Edit distance (insertions, deletions, substitutions) between two strings, by characters.
pub(crate) fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitute = diagonal + usize::from(ca != *cb);
            diagonal = row[j + 1];
            row[j + 1] = substitute.min(row[j] + 1).min(diagonal + 1);
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levenshtein_basics() {
        assert_eq!(levenshtein("", ""), 0);
        assert_eq!(levenshtein("abc", ""), 3);
        assert_eq!(levenshtein("", "abc"), 3);
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        assert_eq!(levenshtein("densty_kgpm3", "density_kgpm3"), 1);
        assert_eq!(levenshtein("flaw", "lawn"), 2);
    }

    #[test]
    fn suggestions() {
        let keys = || TETHER.iter().map(|k| k.name);
        assert_eq!(
            suggest("densty_kgpm3", keys()).as_deref(),
            Some("density_kgpm3")
        );
        assert_eq!(suggest("diameter", keys()).as_deref(), Some("diameter_m"));
        assert_eq!(suggest("COUNT", keys()).as_deref(), Some("count"));
        assert_eq!(suggest("zzzzzzzzzz", keys()), None);
    }
}
