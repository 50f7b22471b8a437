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
    let value = parse_value(raw).map_err(|message| CaseError::BadSet {
        arg: arg.to_string(),
        message,
    })?;
    set_at(root, arg, path.trim(), value)
}

/// Applies `path = value` to the tree as [`apply`] applies `path=VALUE`; errors quote it as
/// `path=VALUE` in TOML syntax.
pub(crate) fn apply_value(root: &mut Table, path: &str, value: Value) -> Result<(), CaseError> {
    let arg = format!("{path}={}", super::literal::inline(&value));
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
    // The section the unknown part is in: its keys are listed, as for a case file.
    let unknown = |section: &str| {
        let hint = keys::suggest(&path, keys::settable_paths().iter().map(String::as_str))
            .map(|s| format!("; did you mean `{s}`?"))
            .unwrap_or_default();
        format!(
            "unknown key `{path}`{hint} (allowed {}: {}; `esail keys` lists them all)",
            keys::section_label(section),
            keys::allowed_keys(section)
        )
    };
    let mut section = keys::ROOT;
    let mut section_name = "";
    for (i, part) in parts.iter().enumerate() {
        let key = section
            .iter()
            .find(|k| k.name == *part)
            .ok_or_else(|| unknown(section_name))?;
        let last = i + 1 == parts.len();
        match key.kind {
            Kind::Table(sub) => {
                section = sub;
                section_name = key.name;
            }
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

/// A TOML value, or the raw text as a string when it is not one (`name=run7`); a number too
/// large for a double (`1e400`) is an error, not a string.
fn parse_value(raw: &str) -> Result<Value, String> {
    let raw = raw.trim();
    match format!("v = {raw}\n").parse::<Table>() {
        Ok(mut table) if table.len() == 1 => {
            if let Some(value) = table.remove("v") {
                return Ok(value);
            }
        }
        // An integer too large for TOML is not a string either.
        Err(e) => {
            if let Some(message) = super::too_large(e.message()) {
                return Err(message);
            }
        }
        Ok(_) => {}
    }
    let numeric = raw
        .trim_start_matches(['+', '-'])
        .starts_with(|c: char| c.is_ascii_digit() || c == '.');
    if numeric
        && raw
            .replace('_', "")
            .parse::<f64>()
            .is_ok_and(|x| x.is_infinite())
    {
        return Err(format!(
            "{raw} is out of range: a double holds at most about 1.8e308"
        ));
    }
    Ok(Value::String(raw.to_string()))
}
