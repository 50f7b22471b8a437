//! Writes a case tree as TOML text: keys in schema order, each with its comment where asked,
//! values as [`super::literal`] writes them.

use super::keys::{Key, Kind, ROOT};
use super::literal::inline;
use toml::{Table, Value};

/// The whole case file: top-level values, then one `[section]` per table, then `[[jam]]`s.
/// `commented`: each key gets a comment line (meaning, unit, range, default) and the optional
/// keys the case leaves out are written commented out, with their defaults.
pub(crate) fn document(root: &Table, commented: bool) -> String {
    let mut out = String::new();
    write_keys(&mut out, root, ROOT, commented);
    for key in ROOT {
        match (key.kind, root.get(key.name)) {
            (Kind::Table(sub), Some(Value::Table(table))) => {
                out.push('\n');
                if commented {
                    out.push_str(&format!("# {}\n", key.meaning));
                }
                out.push_str(&format!("[{}]\n", key.name));
                write_keys(&mut out, table, sub, commented);
                // Its arrays of tables (`[[tether.override]]`), right after its keys.
                for inner in sub {
                    let path = format!("{}.{}", key.name, inner.name);
                    write_entries(&mut out, &path, inner, table.get(inner.name), commented);
                }
            }
            (Kind::Tables(_), entries) => {
                write_entries(&mut out, key.name, key, entries, commented)
            }
            _ => {}
        }
    }
    out
}

/// The `[[path]]` entries of an array-of-tables key; commented, an example when there are none.
fn write_entries(
    out: &mut String,
    path: &str,
    key: &Key,
    entries: Option<&Value>,
    commented: bool,
) {
    let Kind::Tables(sub) = key.kind else {
        return;
    };
    match entries {
        Some(Value::Array(items)) => {
            for item in items {
                if let Value::Table(table) = item {
                    out.push_str(&format!("\n[[{path}]]\n"));
                    write_keys(out, table, sub, commented);
                }
            }
        }
        None if commented => {
            out.push_str(&format!("\n# {} (optional):\n# [[{path}]]\n", key.meaning));
            for k in sub {
                out.push_str(&format!("# {} = {}  # {}\n", k.name, example(k), note(k)));
            }
        }
        _ => {}
    }
}

/// The comment for a key: meaning, unit, range, default.
pub(crate) fn note(key: &Key) -> String {
    let mut parts = vec![key.meaning.to_string()];
    if !key.unit.is_empty() {
        parts.push(key.unit.to_string());
    }
    let range = key.range.describe();
    if !range.is_empty() {
        parts.push(range);
    }
    if !key.required {
        parts.push(format!("default {}", key.default));
    }
    parts.join("; ")
}

/// A value to uncomment: the default where it is a TOML literal, else one of the right kind.
fn example(key: &Key) -> String {
    let literal = format!("v = {}", key.default).parse::<Table>().is_ok();
    if literal && !key.default.is_empty() {
        return key.default.to_string();
    }
    match key.kind {
        // At least every built-in case's initial elements (deployment.max_elements).
        Kind::UInt => "16".into(),
        Kind::Bool => "true".into(),
        Kind::Str => match key.range {
            super::keys::Range::OneOf(words) => format!("{:?}", words[0]),
            _ => "\"\"".into(),
        },
        // A row of a table (deployment.schedule: reel out at 0.2 m/s from the start).
        Kind::Tuples(_) => "[[0.0, 0.2]]".into(),
        // Above every built-in case's initial length (deployment.target_length_m).
        _ => "1000.0".into(),
    }
}

/// `name = value` lines for the keys of `keys` that are present and not sections.
fn write_keys(out: &mut String, table: &Table, keys: &[Key], commented: bool) {
    for key in keys {
        // Sections and arrays of tables ([[jam]], [[tether.override]]) are [`document`]'s.
        if matches!(key.kind, Kind::Table(_) | Kind::Tables(_)) {
            continue;
        }
        match table.get(key.name) {
            Some(value) => {
                if commented {
                    out.push_str(&format!("# {}\n", note(key)));
                }
                out.push_str(&format!("{} = {}\n", key.name, inline(value)));
            }
            None if commented => {
                out.push_str(&format!(
                    "# {} (optional)\n# {} = {}\n",
                    note(key),
                    key.name,
                    example(key)
                ));
            }
            None => {}
        }
    }
}
