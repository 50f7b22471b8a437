//! One TOML value as text that reads back to the same value: floats in their shortest exact
//! form (`1.3271244e20`, not `132712440000000000000.0`), strings on one line. What a case
//! file, a `--set` argument and a message quote a value as.

use toml::Value;

/// One value as inline TOML.
pub(crate) fn inline(value: &Value) -> String {
    match value {
        Value::Float(x) => float(*x),
        Value::String(s) => string(s),
        Value::Array(items) => {
            let items: Vec<String> = items.iter().map(inline).collect();
            format!("[{}]", items.join(", "))
        }
        Value::Table(table) => {
            let entries: Vec<String> = table
                .iter()
                .map(|(k, v)| format!("{} = {}", bare_or_quoted(k), inline(v)))
                .collect();
            format!("{{ {} }}", entries.join(", "))
        }
        other => other.to_string(),
    }
}

/// Text that reads back to the same `f64`, always with a `.` or an exponent: the plain form
/// (`400.0`, `0.0005`) unless the exponent form is much shorter (`1e6`, `1.3271244e20`).
fn float(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    let plain = format!("{x:?}");
    let exponent = format!("{x:e}");
    if exponent.len() + 4 <= plain.len() {
        exponent
    } else {
        plain
    }
}

/// A one-line TOML basic string.
fn string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn bare_or_quoted(key: &str) -> String {
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare { key.to_string() } else { string(key) }
}
