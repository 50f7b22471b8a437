//! The CSV tables a case may point to: an observed solar wind (`esail.wind_file`) and a
//! voltage schedule (`esail.modulation.file`). A header row names the columns; the times
//! increase strictly; every value is a finite number.

use super::CaseError;
use crate::force::esail::Series;

/// The most bytes of a table read: a year of one-minute rows is about 20 MB.
pub const MAX_TABLE_BYTES: u64 = 64 << 20;

/// The table at `path`, whose header must be `columns` (the first one the time, `t_s`), as a
/// [`Series`] of the other columns; `key` names the case key in errors.
pub fn read(path: &str, key: &str, columns: &[String]) -> Result<Series, CaseError> {
    use std::io::Read;
    let fail = |message: String| CaseError::Invalid {
        field: key.to_string(),
        message: format!("{path}: {message}"),
    };
    let file = std::fs::File::open(path).map_err(|e| fail(format!("cannot be read ({e})")))?;
    let mut text = String::new();
    file.take(MAX_TABLE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| fail(format!("cannot be read ({e})")))?;
    if text.len() as u64 > MAX_TABLE_BYTES {
        return Err(fail(format!(
            "is larger than {} MiB",
            MAX_TABLE_BYTES >> 20
        )));
    }
    parse(&text, columns).map_err(fail)
}

/// [`read`] on text already in memory.
pub fn parse(text: &str, columns: &[String]) -> Result<Series, String> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| format!("no header row ({e})"))?
        .iter()
        .map(str::to_string)
        .collect();
    if header != columns {
        return Err(format!(
            "the header must be `{}`, found `{}`",
            columns.join(","),
            header.join(",")
        ));
    }
    let mut series = Series {
        t: Vec::new(),
        columns: vec![Vec::new(); columns.len() - 1],
    };
    for (n, record) in reader.records().enumerate() {
        let line = n + 2;
        let record = record.map_err(|e| format!("line {line}: {e}"))?;
        for (k, field) in record.iter().enumerate() {
            let x: f64 = field
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| {
                    format!(
                        "line {line}, {}: `{field}` is not a finite number",
                        columns[k]
                    )
                })?;
            if k == 0 {
                if let Some(&last) = series.t.last()
                    && x <= last
                {
                    return Err(format!(
                        "line {line}: the times must increase, found {x} after {last}"
                    ));
                }
                series.t.push(x);
            } else {
                series.columns[k - 1].push(x);
            }
        }
    }
    if series.t.is_empty() {
        return Err("has no rows".into());
    }
    Ok(series)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cols(names: &[&str]) -> Vec<String> {
        names.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn a_table_is_read_and_interpolated_between_its_rows() {
        let s = parse(
            "t_s,u_mps,n_m3\n# a comment\n0,400e3,7e6\n10, 500e3 ,5e6\n",
            &cols(&["t_s", "u_mps", "n_m3"]),
        )
        .unwrap();
        assert_eq!(s.t, [0.0, 10.0]);
        assert_eq!(s.at(0, 5.0), 450e3);
        assert_eq!(s.at(1, -1.0), 7e6);
        assert_eq!(s.at(1, 11.0), 5e6);
        assert_eq!(s.next_row(0.0), Some(10.0));
        assert_eq!(s.next_row(10.0), None);
    }

    #[test]
    fn a_bad_table_says_what_is_wrong_and_where() {
        let c = cols(&["t_s", "g_1"]);
        for (text, says) in [
            ("t,g_1\n0,1\n", "the header must be `t_s,g_1`"),
            ("t_s,g_1\n", "has no rows"),
            ("t_s,g_1\n0,1\n0,0.5\n", "line 3: the times must increase"),
            ("t_s,g_1\n0,x\n", "line 2, g_1: `x` is not a finite number"),
            ("t_s,g_1\n0,inf\n", "is not a finite number"),
            ("t_s,g_1\n0,1,2\n", "line 2"),
        ] {
            let e = parse(text, &c).unwrap_err();
            assert!(e.contains(says), "{text:?}: {e}");
        }
    }
}
