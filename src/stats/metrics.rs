//! The long metrics table `sessions/<subject>/trials.csv`: one row per value.
//!
//! ```text
//! subject,trial,exo,load_kg,repetition,cycle,variable,unit,value
//! S01,exo_8kg_1,true,8.0,1,1,peak_pct_mvc_LES,%MVC,41.7
//! S01,exo_8kg_1,true,8.0,1,,mdf_hz_LES,Hz,78.2
//! ```
//! `cycle` is empty for whole-trial values. Every stage adds its rows here.

use std::path::{Path, PathBuf};

use crate::format::{push_field, push_num};
use crate::model::{TrialMeta, Variable};

/// One value of one variable of one trial (and cycle).
#[derive(Debug, Clone, PartialEq)]
pub struct MetricRow {
    /// Subject id.
    pub subject: String,
    /// Trial id.
    pub trial: String,
    /// With the exoskeleton.
    pub exo: bool,
    /// Hand load, kg.
    pub load_kg: f64,
    /// Repetition.
    pub repetition: u32,
    /// Cycle number from 1, `None` for whole-trial values.
    pub cycle: Option<u32>,
    /// Variable name, e.g. `peak_pct_mvc_LES`.
    pub variable: String,
    /// Unit, e.g. `%MVC`.
    pub unit: String,
    /// Value (NaN = not available, e.g. a flagged metric).
    pub value: f64,
}

impl MetricRow {
    /// The value of `variable` of a trial (and cycle): the name and unit come
    /// from the variable, never spelled again by the caller.
    pub fn of(meta: &TrialMeta, cycle: Option<u32>, variable: &Variable, value: f64) -> MetricRow {
        MetricRow {
            subject: meta.subject.clone(),
            trial: meta.id.clone(),
            exo: meta.exo,
            load_kg: meta.load_kg,
            repetition: meta.repetition,
            cycle,
            variable: variable.to_string(),
            unit: variable.unit().to_string(),
            value,
        }
    }
}

/// The header of `trials.csv`.
pub const HEADER: &str = "subject,trial,exo,load_kg,repetition,cycle,variable,unit,value";

/// Render rows as `trials.csv`.
pub fn to_csv(rows: &[MetricRow]) -> String {
    let mut out = String::with_capacity(64 * rows.len() + 64);
    out.push_str(HEADER);
    out.push('\n');
    let mut int = itoa::Buffer::new();
    for r in rows {
        push_field(&mut out, &r.subject);
        out.push(',');
        push_field(&mut out, &r.trial);
        out.push_str(if r.exo { ",true," } else { ",false," });
        push_num(&mut out, r.load_kg);
        out.push(',');
        out.push_str(int.format(r.repetition));
        out.push(',');
        if let Some(c) = r.cycle {
            out.push_str(int.format(c));
        }
        out.push(',');
        push_field(&mut out, &r.variable);
        out.push(',');
        push_field(&mut out, &r.unit);
        out.push(',');
        push_num(&mut out, r.value);
        out.push('\n');
    }
    out
}

/// A `trials.csv` that cannot be read.
#[derive(Debug, thiserror::Error)]
#[error("{}:{line}: {message}", path.display())]
pub struct MetricsError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// Split a CSV line honouring double quotes.
/// The cells of one CSV line (double quotes as `format::field` writes them).
pub fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (false, '"') => quoted = true,
            (false, ',') => out.push(std::mem::take(&mut cur)),
            (_, c) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// NaN is "not available"; an infinite value or load is no measurement
/// (spinelab never writes one): the message names the cell.
fn check_finite(c: &[String], load_kg: f64, value: f64) -> Result<(), String> {
    let (name, cell) = match (load_kg.is_finite(), value.is_infinite()) {
        (false, _) => ("load_kg", &c[3]),
        (true, true) => ("value", &c[8]),
        (true, false) => return Ok(()),
    };
    Err(format!(
        "{name} `{cell}` is not finite (a value is a number, or NaN when not available)"
    ))
}

/// Parse `trials.csv` text; `path` is used in messages.
pub fn parse_csv(text: &str, path: &Path) -> Result<Vec<MetricRow>, MetricsError> {
    let err = |line: usize, message: String| MetricsError {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim_end_matches('\r') == HEADER => {}
        Some((_, h)) => {
            return Err(err(
                1,
                format!("expected the header `{HEADER}`, found `{h}`"),
            ));
        }
        None => return Err(err(1, "empty file".into())),
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        let line_no = i + 1;
        let line = line.trim_end_matches('\r');
        if line.is_empty() {
            continue;
        }
        let c = split_csv(line);
        if c.len() != 9 {
            return Err(err(
                line_no,
                format!("expected 9 fields, found {}", c.len()),
            ));
        }
        let exo = match c[2].as_str() {
            "true" => true,
            "false" => false,
            o => {
                return Err(err(
                    line_no,
                    format!("exo must be `true` or `false`, found `{o}`"),
                ));
            }
        };
        let number = |k: usize, name: &str| -> Result<f64, MetricsError> {
            c[k].parse::<f64>()
                .map_err(|_| err(line_no, format!("{name} `{}` is not a number", c[k])))
        };
        let load_kg = number(3, "load_kg")?;
        let repetition = c[4]
            .parse::<u32>()
            .map_err(|_| err(line_no, format!("repetition `{}` is not an integer", c[4])))?;
        let cycle = if c[5].is_empty() {
            None
        } else {
            Some(
                c[5].parse::<u32>()
                    .map_err(|_| err(line_no, format!("cycle `{}` is not an integer", c[5])))?,
            )
        };
        let value = number(8, "value")?;
        check_finite(&c, load_kg, value).map_err(|m| err(line_no, m))?;
        rows.push(MetricRow {
            subject: c[0].clone(),
            trial: c[1].clone(),
            exo,
            load_kg,
            repetition,
            cycle,
            variable: c[6].clone(),
            unit: c[7].clone(),
            value,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 34 item 6: `inf` in a trials.csv is an error naming the file
    /// and line (it used to panic the statistics); NaN stays "not available".
    #[test]
    fn an_infinite_value_is_an_error_with_its_line() {
        let text =
            format!("{HEADER}\nS01,t,true,8,1,1,peak_x,N,NaN\nS01,t,true,8,1,2,peak_x,N,inf\n");
        let e = parse_csv(&text, Path::new("S01/trials.csv")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "S01/trials.csv:3: value `inf` is not finite (a value is a number, or NaN when not available)"
        );
        let ok = format!("{HEADER}\nS01,t,true,8,1,1,peak_x,N,NaN\n");
        assert!(
            parse_csv(&ok, Path::new("t.csv")).unwrap()[0]
                .value
                .is_nan()
        );
    }

    #[test]
    fn round_trip() {
        let rows = vec![
            MetricRow {
                subject: "S01".into(),
                trial: "exo_8kg_1".into(),
                exo: true,
                load_kg: 8.0,
                repetition: 1,
                cycle: Some(1),
                variable: "peak_pct_mvc_LES".into(),
                unit: "%MVC".into(),
                value: 41.7,
            },
            MetricRow {
                subject: "S,02".into(),
                trial: "t".into(),
                exo: false,
                load_kg: 0.0,
                repetition: 2,
                cycle: None,
                variable: "mdf_hz_LES".into(),
                unit: "Hz".into(),
                value: f64::NAN,
            },
        ];
        let text = to_csv(&rows);
        let back = parse_csv(&text, Path::new("t.csv")).unwrap();
        assert_eq!(back[0], rows[0]);
        assert_eq!(back[1].subject, "S,02");
        assert!(back[1].value.is_nan());
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_csv(
            &format!("{HEADER}\nS01,t,maybe,0,1,,v,u,1\n"),
            Path::new("t.csv"),
        )
        .unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.to_string().contains("maybe"));
    }
}
