//! `--set dotted.key=VALUE` overrides, applied on the TOML tree of a case so that every key of
//! the schema can be set, including optional ones the case leaves out.

use super::CaseError;
use super::keys::{self, Kind};
use toml::{Table, Value};

/// Applies one `key=VALUE` to the tree of a case, then re-checks the whole tree against the key
/// schema (unknown keys inside a table value, wrong types, arrays of the wrong length).
pub(crate) fn apply(root: &mut Table, arg: &str) -> Result<(), CaseError> {
    let Some((path, raw)) = arg.split_once('=') else {
        return Err(CaseError::BadSet {
            arg: arg.to_string(),
            message: "expected KEY=VALUE, e.g. tether.density_kgpm3=1440.0".into(),
        });
    };
    set_at(root, arg, path.trim(), parse_value(raw))
}

/// Applies `path = value` to the tree as [`apply`] applies `path=VALUE`; errors quote it as
/// `path=VALUE` in TOML syntax.
pub(crate) fn apply_value(root: &mut Table, path: &str, value: Value) -> Result<(), CaseError> {
    let arg = format!("{path}={}", super::write::inline(&value));
    set_at(root, &arg, path.trim(), value)
}

fn set_at(root: &mut Table, arg: &str, path: &str, value: Value) -> Result<(), CaseError> {
    let bad = |message: String| CaseError::BadSet {
        arg: arg.to_string(),
        message,
    };
    let parts: Vec<&str> = path.split('.').map(str::trim).collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(format!(
            "`{path}` is not a dotted key like tether.density_kgpm3"
        )));
    }
    check_path(&parts).map_err(bad)?;

    let mut table = &mut *root;
    for section in &parts[..parts.len() - 1] {
        let entry = table
            .entry(section.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        table = match entry {
            Value::Table(inner) => inner,
            _ => return Err(bad(format!("`{section}` is not a table in this case"))),
        };
    }
    table.insert(parts[parts.len() - 1].to_string(), value);

    keys::check_tree(root).map_err(|e| bad(e.to_string()))
}

/// Checks that a dotted path names a key (or a whole section) of the schema.
fn check_path(parts: &[&str]) -> Result<(), String> {
    let path = parts.join(".");
    let unknown = || {
        let hint = keys::suggest(&path, keys::settable_paths().iter().map(String::as_str))
            .map(|s| format!("; did you mean `{s}`?"))
            .unwrap_or_default();
        format!("unknown key `{path}`{hint}")
    };
    let mut section = keys::ROOT;
    for (i, part) in parts.iter().enumerate() {
        let key = section
            .iter()
            .find(|k| k.name == *part)
            .ok_or_else(unknown)?;
        let last = i + 1 == parts.len();
        match key.kind {
            Kind::Table(sub) => section = sub,
            Kind::Tables(_) if !last => {
                return Err(format!(
                    "`{}` is an array of tables; set it whole, e.g. \
                     {}=[{{tether=1,time_s=100.0}}]",
                    key.name, key.name
                ));
            }
            kind if !last => {
                let field = parts[..=i].join(".");
                return Err(format!(
                    "`{field}` is {}; it has no sub-keys",
                    keys::describe(kind)
                ));
            }
            _ => {}
        }
    }
    Ok(())
}

/// A TOML value, or the raw text as a string when it is not one (`name=run7`).
fn parse_value(raw: &str) -> Value {
    let raw = raw.trim();
    if let Ok(mut table) = format!("v = {raw}\n").parse::<Table>()
        && table.len() == 1
        && let Some(value) = table.remove("v")
    {
        return value;
    }
    Value::String(raw.to_string())
}
