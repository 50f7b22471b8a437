//! Case input: the schema, the built-in cases A-J, reading and writing case files as TOML,
//! `--set` overrides, and validation.
//!
//! The usual way in is [`resolve`]: a built-in name or a file, then overrides, then
//! [`validate`]. Every error names the dotted field (`tether.diameter_m`) or the file, says
//! what is wrong and what is allowed.

mod schema;
pub use schema::*;

pub mod estimate;
mod keys;
mod literal;
mod presets;
mod set;
pub mod table;
mod validate;
mod write;

pub use validate::{unresolved_slack, validate, warnings};

use std::path::{Path, PathBuf};

/// Why a case could not be read, overridden or accepted.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The case file could not be read.
    #[error("cannot read case file {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why it could not be read.
        source: std::io::Error,
    },
    /// The text is not TOML. `line` and `column` count from 1 (0: position unknown).
    #[error("{}", parse_message(origin, *line, *column, message))]
    Parse {
        /// The file name, or whatever labels the text.
        origin: String,
        /// Line of the error, from 1.
        line: usize,
        /// Column of the error in characters, from 1.
        column: usize,
        /// The TOML parser's message.
        message: String,
    },
    /// A key the schema does not have. `section` is `""` at the top level.
    #[error("{}", unknown_key_message(key, section, suggestion.as_deref()))]
    UnknownKey {
        /// The key as written.
        key: String,
        /// The section it is in (`"tether"`, `"jam"`), `""` at the top level.
        section: String,
        /// The closest key of that section, if one is close.
        suggestion: Option<String>,
    },
    /// A value that is missing, of the wrong type, or out of range.
    #[error("{field}: {message}")]
    Invalid {
        /// Dotted path of the field (`tether.diameter_m`, `jam[0].time_s`).
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// Case input longer than [`MAX_INPUT_BYTES`] (an endless stream, a file that is not a
    /// case): refused before it fills memory.
    #[error(
        "{origin}: more than {} MiB of case input; a case file is a few kB (is this the \
         right file?)",
        MAX_INPUT_BYTES >> 20
    )]
    TooLarge {
        /// The file, or `<stdin>`.
        origin: String,
    },
    /// No built-in case has this name.
    #[error("unknown built-in case `{name}`; the built-in cases are {}", available.join(", "))]
    UnknownCase {
        /// The name asked for.
        name: String,
        /// The built-in names.
        available: Vec<String>,
    },
    /// A `--set KEY=VALUE` that names no key or gives a value the key cannot take.
    #[error("{}: {message}", crate::words::set_arg(arg))]
    BadSet {
        /// The whole `KEY=VALUE` argument.
        arg: String,
        /// What is wrong with it.
        message: String,
    },
}

impl CaseError {
    /// The dotted key the error is about (`tether.diameter_m`, `jam[0].time_s`), when it is
    /// about one key: the same name its message starts with or quotes.
    pub fn field(&self) -> Option<String> {
        match self {
            CaseError::Invalid { field, .. } => Some(field.clone()),
            CaseError::UnknownKey { key, section, .. } if section.is_empty() => Some(key.clone()),
            CaseError::UnknownKey { key, section, .. } => Some(format!("{section}.{key}")),
            CaseError::BadSet { arg, .. } => Some(
                arg.split_once('=')
                    .map_or(arg.as_str(), |(k, _)| k)
                    .trim()
                    .to_string(),
            ),
            CaseError::Io { .. }
            | CaseError::Parse { .. }
            | CaseError::TooLarge { .. }
            | CaseError::UnknownCase { .. } => None,
        }
    }
}

fn parse_message(origin: &str, line: usize, column: usize, message: &str) -> String {
    if line == 0 {
        format!("{origin}: malformed TOML: {message}")
    } else {
        format!("{origin}: malformed TOML at line {line}, column {column}: {message}")
    }
}

fn unknown_key_message(key: &str, section: &str, suggestion: Option<&str>) -> String {
    let hint = suggestion
        .map(|s| format!("; did you mean `{s}`?"))
        .unwrap_or_default();
    format!(
        "unknown key `{key}` {}{hint} (allowed there: {})",
        keys::section_label(section),
        keys::allowed_keys(section)
    )
}

/// Where a case comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum CaseSource {
    /// A built-in case by name (`"A"`..`"J"`, any case).
    Builtin(String),
    /// A TOML case file.
    File(PathBuf),
    /// TOML text (read from stdin) and the label its errors carry.
    Text(String, String),
}

/// The names of the built-in cases: the paper's `"A"`..`"J"`, then the deployments beyond it
/// (`"deploy-2km"`, `"deploy-20km"`, `"sail-100x20km"`) and the E-sail's cases.
pub fn builtin_names() -> &'static [&'static str] {
    presets::NAMES
}

/// The names of the paper's cases (its Table 3): `["A", "B", ..., "J"]`.
pub fn paper_names() -> &'static [&'static str] {
    presets::PAPER
}

/// A built-in case by name, ignoring letter case (`"e"` is case E).
pub fn builtin(name: &str) -> Result<Case, CaseError> {
    let name = name.trim();
    presets::NAMES
        .iter()
        .find(|n| n.eq_ignore_ascii_case(name))
        .and_then(|n| presets::preset(n))
        .ok_or_else(|| CaseError::UnknownCase {
            name: name.to_string(),
            available: builtin_names().iter().map(|s| s.to_string()).collect(),
        })
}

/// A constant-length sail of `count` tethers of `n` elements each: case A otherwise, anchors
/// evenly spaced on a circle of radius 2 m in the spin plane z = 0, zero initial angles. The
/// benchmarks' sails of any size (`esail bench`'s scaling, solver, refresh and large groups).
pub fn scaling_case(count: usize, n: usize) -> Result<Case, CaseError> {
    let mut c = builtin("A")?;
    c.name = format!("bench-scaling-{count}x{n}");
    c.tether.count = count;
    c.tether.anchors_m = rim_anchors(count, 2.0);
    c.tether.initial_alpha_deg = Some(vec![0.0; count]);
    c.tether.initial_beta_deg = Some(vec![0.0; count]);
    c.tether.initial_elements = n;
    Ok(c)
}

/// `count` anchors evenly spaced on the circle of `radius` (m) in the spin plane z = 0, the
/// first on +x and the rest counter-clockwise (the spin's sense): case A's four for 4 on its
/// 2 m rim.
pub fn rim_anchors(count: usize, radius: f64) -> Vec<[f64; 3]> {
    (0..count)
        .map(|j| {
            let phi = std::f64::consts::TAU * j as f64 / count as f64;
            [radius * phi.cos(), radius * phi.sin(), 0.0]
        })
        .collect()
}

/// A built-in case as complete TOML text (every key written, defaults included), which
/// [`from_toml_str`] reads back to an equal [`Case`].
pub fn builtin_toml(name: &str) -> Result<String, CaseError> {
    builtin(name).map(|case| to_toml(&case))
}

/// A case as TOML text, keys in schema order and every field written.
///
/// # Panics
///
/// Only if a count in `case` exceeds `i64::MAX`, which TOML cannot hold (no case read from
/// TOML can have one).
pub fn to_toml(case: &Case) -> String {
    write::document(
        &tree(case).expect("a case with TOML-sized integers serializes"),
        false,
    )
}

/// [`to_toml`] with a comment on every key (meaning, unit, range, default) and the optional
/// keys the case leaves out written commented out: a case file to edit (`esail case A`).
/// Reads back to an equal [`Case`].
pub fn to_toml_commented(case: &Case) -> String {
    write::document(
        &tree(case).expect("a case with TOML-sized integers serializes"),
        true,
    )
}

/// One row per case key: dotted path, kind, default, unit, range, meaning, from the same
/// table that validation uses, so both listings below show the ranges that are enforced.
fn key_rows() -> Vec<[String; 6]> {
    keys::all_keys()
        .into_iter()
        .map(|(path, key)| {
            let default = if key.required {
                "required".to_string()
            } else {
                key.default.to_string()
            };
            [
                path,
                keys::describe(key.kind),
                default,
                key.unit.to_string(),
                key.range.describe(),
                key.meaning.to_string(),
            ]
        })
        .collect()
}

/// Every case key, one per line: dotted path, kind, default, unit, range, meaning, from the
/// same table that validation uses (`esail keys`).
pub fn keys_table() -> String {
    let rows = key_rows();
    let head = ["key", "kind", "default", "unit", "range", "meaning"].map(String::from);
    let mut widths = [0; 5];
    for row in std::iter::once(&head).chain(&rows) {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    for row in std::iter::once(&head).chain(&rows) {
        let mut line = String::new();
        for (i, cell) in row.iter().enumerate() {
            if i < 5 {
                line.push_str(&format!("{cell:<w$}  ", w = widths[i]));
            } else {
                line.push_str(cell);
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// The key table as a Markdown page (`esail keys --markdown`, committed as
/// `docs/guide/keys.md`): one section per top-level table, each key a row. The page is
/// generated, so a test can compare the committed copy with this and catch a stale one.
pub fn keys_markdown() -> String {
    // Cell text is plain prose from the table; escape what Markdown would read as markup
    // (a `|` ends a cell, `<` opens an HTML tag, `*` emphasis).
    fn cell(text: &str) -> String {
        text.replace('|', "\\|")
            .replace('<', "&lt;")
            .replace('*', "\\*")
    }
    fn code(text: &str) -> String {
        if text.is_empty() {
            String::new()
        } else {
            format!("`{}`", text.replace('|', "\\|"))
        }
    }
    let mut out = String::from(
        "# Case keys\n\n\
         <!-- Generated by `esail keys --markdown` from the table that validation uses \
         (src/case/keys.rs); tests/docs.rs fails when this page differs. Do not edit by hand. -->\n\n\
         Every key of a case file, by its dotted path (the name `--set` and sweep files use). \
         *Kind* is the TOML type, *default* the value a case that leaves the key out gets \
         (`required`: the case must give it), *range* what validation accepts. \
         `esail keys` prints the same table in a terminal; `esail case A` prints a whole case \
         with every key commented.\n",
    );
    // Top-level scalars (`name`, `description`) come first under their own heading; every
    // other key is under the table it belongs to.
    let mut section = None;
    for row in key_rows() {
        let is_table = row[1] == "a table" || row[1] == "an array of tables";
        let top = if is_table || row[0].contains('.') {
            row[0].split('.').next().unwrap_or_default().to_string()
        } else {
            String::new()
        };
        if section.as_ref() != Some(&top) {
            if top.is_empty() {
                out.push_str("\n## Top level\n\n");
            } else {
                out.push_str(&format!("\n## `{top}`\n\n"));
            }
            out.push_str("| key | kind | default | unit | range | meaning |\n");
            out.push_str("| --- | --- | --- | --- | --- | --- |\n");
            section = Some(top);
        }
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            code(&row[0]),
            cell(&row[1]),
            // `required` is a word, not a value to type.
            if row[2] == "required" {
                row[2].clone()
            } else {
                code(&row[2])
            },
            cell(&row[3]),
            cell(&row[4]),
            cell(&row[5]),
        ));
    }
    out
}

/// Reads a case from TOML text. `origin` (a file name, `"--case A"`, ...) labels parse errors.
///
/// Malformed TOML gives [`CaseError::Parse`] with a 1-based line and column; a key the schema
/// does not have gives [`CaseError::UnknownKey`] with the closest key of its section; a missing
/// key or a value of the wrong type gives [`CaseError::Invalid`] naming the field. Ranges are
/// not checked here: see [`validate`].
pub fn from_toml_str(text: &str, origin: &str) -> Result<Case, CaseError> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let (line, column) = e
            .span()
            .map(|span| line_column(text, span.start))
            .unwrap_or((0, 0));
        CaseError::Parse {
            origin: origin.to_string(),
            line,
            column,
            message: too_large(e.message()).unwrap_or_else(|| e.message().to_string()),
        }
    })?;
    keys::check_tree(&table)?;
    from_tree(table)
}

/// The most case input read (a file or stdin). Cases of thousands of tethers, each anchor
/// and angle written out, take well under a MiB; more is an endless stream (`/dev/zero`, a
/// pipe left open) or the wrong file, and is refused rather than read into memory.
pub const MAX_INPUT_BYTES: u64 = 8 << 20;

/// At most [`MAX_INPUT_BYTES`] of case text from `input` (`origin` names it in errors).
pub fn read_input(input: impl std::io::Read, origin: &str) -> Result<String, CaseError> {
    use std::io::Read;
    let mut bytes = Vec::new();
    let io = |source| CaseError::Io {
        path: PathBuf::from(origin),
        source,
    };
    input
        .take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(CaseError::TooLarge {
            origin: origin.to_string(),
        });
    }
    String::from_utf8(bytes).map_err(|e| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        ))
    })
}

/// Reads a case file (see [`from_toml_str`]), at most [`MAX_INPUT_BYTES`] of it.
pub fn load(path: &Path) -> Result<Case, CaseError> {
    let origin = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| CaseError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let text = read_input(file, &origin)?;
    let mut case = from_toml_str(&text, &origin)?;
    // A case file's tables are found beside it.
    if let Some(e) = case.esail.as_mut() {
        e.anchor_paths(path.parent().unwrap_or(Path::new(".")));
    }
    Ok(case)
}

/// Applies `--set` overrides in order, each `dotted.key=VALUE` with VALUE in TOML syntax
/// (`tether.density_kgpm3=1.44`, `spin.rate_degps=[0,0,0.5]`, `name="x"`,
/// `jam=[{tether=1,time_s=100.0}]`); a VALUE that is not TOML is taken as a string
/// (`name=run7`). Optional keys the case leaves out can be set too. Does not validate.
pub fn apply_sets(case: Case, sets: &[String]) -> Result<Case, CaseError> {
    if sets.is_empty() {
        return Ok(case);
    }
    let mut table = tree(&case)?;
    for arg in sets {
        set::apply(&mut table, arg)?;
    }
    from_tree(table)
}

/// Applies overrides given as values rather than text (a scripting front end's `set=`):
/// each `(dotted.key, value)` is checked and applied as `--set dotted.key=VALUE` is, and an
/// error quotes it in that form. Does not validate.
pub fn apply_values(case: Case, sets: &[(String, toml::Value)]) -> Result<Case, CaseError> {
    if sets.is_empty() {
        return Ok(case);
    }
    let mut table = tree(&case)?;
    for (key, value) in sets {
        set::apply_value(&mut table, key, value.clone())?;
    }
    from_tree(table)
}

/// A case from its TOML tree (as a case file parses to), with the key-schema checks of
/// [`from_toml_str`]. Ranges are not checked here: see [`validate`].
pub fn from_table(table: toml::Table) -> Result<Case, CaseError> {
    keys::check_tree(&table)?;
    from_tree(table)
}

/// The TOML tree of a case: every field, as [`to_toml`] writes it.
pub fn to_table(case: &Case) -> Result<toml::Table, CaseError> {
    tree(case)
}

/// The case to run: loaded from `source`, overridden by `sets`, validated.
pub fn resolve(source: CaseSource, sets: &[String]) -> Result<Case, CaseError> {
    let case = match source {
        CaseSource::Builtin(name) => builtin(&name)?,
        CaseSource::File(path) => load(&path)?,
        CaseSource::Text(text, origin) => from_toml_str(&text, &origin)?,
    };
    let mut case = apply_sets(case, sets)?;
    // Those set on the command line (or in text from stdin), in the working directory.
    if let Some(e) = case.esail.as_mut() {
        e.anchor_paths(Path::new("."));
    }
    validate(&case)?;
    Ok(case)
}

/// The TOML tree of a case.
fn tree(case: &Case) -> Result<toml::Table, CaseError> {
    match toml::Value::try_from(case) {
        Ok(toml::Value::Table(table)) => Ok(table),
        other => Err(CaseError::Invalid {
            field: "case".into(),
            message: match other {
                Err(e) => format!("cannot be written as TOML: {e}"),
                Ok(_) => "did not serialize to a TOML table".into(),
            },
        }),
    }
}

/// A case from a tree that has passed [`keys::check_tree`]. Serde refuses nothing that check
/// lets through unless the key schema and `schema.rs` disagree; the field is named even then.
fn from_tree(table: toml::Table) -> Result<Case, CaseError> {
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| {
            let text = e.to_string();
            // The tree deserializer appends "in `dotted.key`" to its message.
            let (message, field) = match text.trim_end().rsplit_once("\nin `") {
                Some((message, field)) => (message.trim(), field.trim_end_matches('`')),
                None => (text.trim(), "case"),
            };
            CaseError::Invalid {
                field: field.to_string(),
                message: message.to_string(),
            }
        })
}

/// The TOML parser's words for an integer beyond `i64` ("invalid type: integer `1...` as
/// i128, expected any valid TOML value") said plainly, or None for any other message.
pub(crate) fn too_large(message: &str) -> Option<String> {
    let rest = message.split_once("integer `")?.1;
    let (digits, tail) = rest.split_once('`')?;
    tail.starts_with(" as i128").then(|| {
        format!(
            "integer {digits} is too large: a TOML integer is at most {} (a number key also \
             takes a float, e.g. 1e20)",
            i64::MAX
        )
    })
}

/// 1-based line and column (in characters) of byte offset `at` in `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..at.min(text.len())];
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
    // Count characters, not bytes: skip UTF-8 continuation bytes.
    let column = 1 + before[line_start..]
        .iter()
        .filter(|&&b| b & 0xC0 != 0x80)
        .count();
    (line, column)
}

/// The dotted keys whose values differ between two cases (`integrator.t_end_s`, `jam`),
/// in schema order.
pub fn differences(a: &Case, b: &Case) -> Vec<String> {
    fn walk(prefix: &str, a: &toml::Table, b: &toml::Table, out: &mut Vec<String>) {
        let mut keys: Vec<&String> = a.keys().collect();
        keys.extend(b.keys().filter(|k| !a.contains_key(*k)));
        for k in keys {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match (a.get(k), b.get(k)) {
                (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                    walk(&path, x, y, out)
                }
                (x, y) if x != y => out.push(path),
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    if let (Ok(x), Ok(y)) = (tree(a), tree(b)) {
        walk("", &x, &y, &mut out);
    } else if a != b {
        out.push("case".into());
    }
    out
}
