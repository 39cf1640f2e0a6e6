//! The header rows of the two Delsys layouts, read into one column list.
//!
//! Trigno Discover (1.5 and later; 1.4 writes the rate into the label and
//! has no rate row):
//! ```text
//! Application:, Trigno Discover (1.6.4)
//! Date/Time:, 12/6/2024 12:37:52 PM
//! Collection Length (seconds):, 0.112500
//! EMG 01 04498 (54717), , , , Analog 13 00125 (62202), ...   <- sensor, then blanks
//! sensor mode: 45, , , , sensor mode: 41, ...
//! EMG 1 (mV), ACC X (G), ACC Y (G), ACC Z (G), Analog 1 (V), ...
//! 1925.9259 Hz, 74.0741 Hz, 74.0741 Hz, 74.0741 Hz, 2222.2222 Hz, ...
//! ```
//! Exported "with Time Series", each signal follows its own time column
//! (`EMG 1 Time Series (s)`, blank in the rate row). EMGworks has one row:
//! `X[s],"Avanti sensor 1: EMG 1",X[s],"Avanti sensor 1: ACC.X 1",...`.

use std::io::BufRead;
use std::path::Path;

use super::{Column, Timing};
use crate::ingest::error::{ErrorKind, IngestError};
use crate::ingest::lines::{LineReader, header_cells, width_without_padding};
use crate::ingest::number::parse_f64;
use crate::units::{Quantity, Unit, parse_unit};

/// What the header rows give.
pub(super) struct Header {
    /// The application and version as written (`Trigno Discover (1.6.4)`).
    pub application: String,
    /// Discover's `Collection Length (seconds)`.
    pub collection_length_s: Option<f64>,
    /// The columns, in file order.
    pub columns: Vec<Column>,
    /// A data row met while looking for the rate row (Discover 1.4).
    pub first_row: Option<(usize, Vec<u8>, bool)>,
}

/// One header cell: a signal or the time column of the signal after it.
enum Label {
    Value {
        component: String,
        unit: Option<String>,
        rate_hz: Option<f64>,
    },
    Time {
        component: String,
    },
}

/// The next line as trimmed cells, or an error naming what was expected.
fn row<R: BufRead>(
    lines: &mut LineReader<R>,
    path: &Path,
    expected: &'static str,
) -> Result<(usize, Vec<String>), IngestError> {
    let io = |e| IngestError::file(path, ErrorKind::Io(e));
    match lines.next_line().map_err(io)? {
        Some(l) => Ok((l.no, header_cells(l.text, b','))),
        None => Err(IngestError::file(
            path,
            ErrorKind::MissingHeader {
                expected,
                found: "the end of the file".into(),
            },
        )),
    }
}

/// `cells[1]` of a `Key:, value` row whose key starts with `key`.
fn keyed(
    cells: &[String],
    key: &'static str,
    line: usize,
    path: &Path,
) -> Result<String, IngestError> {
    match cells {
        [k, v, ..] if k.starts_with(key) => Ok(v.trim().to_string()),
        _ => Err(IngestError::at_line(
            path,
            line,
            ErrorKind::MissingHeader {
                expected: key,
                found: cells.join(","),
            },
        )),
    }
}

/// The header of a Trigno Discover export (its first line already read as
/// `first`).
pub(super) fn discover<R: BufRead>(
    lines: &mut LineReader<R>,
    first: &[String],
    path: &Path,
) -> Result<Header, IngestError> {
    let application = keyed(first, "Application:", 1, path)?;
    let (n, cells) = row(lines, path, "`Date/Time:` row")?;
    keyed(&cells, "Date/Time:", n, path)?;
    let (n, cells) = row(lines, path, "`Collection Length (seconds):` row")?;
    let length = keyed(&cells, "Collection Length", n, path)?;
    let collection_length_s = parse_f64(length.as_bytes(), false);
    let (_, sensors) = row(lines, path, "sensor row")?;
    let (n, modes) = row(lines, path, "`sensor mode:` row")?;
    if !modes.first().is_some_and(|m| m.starts_with("sensor mode")) {
        return Err(IngestError::at_line(
            path,
            n,
            ErrorKind::MissingHeader {
                expected: "`sensor mode:` row",
                found: modes.join(","),
            },
        ));
    }
    let (label_line, labels) = row(lines, path, "signal label row (`EMG 1 (mV), ...`)")?;
    let width = width_without_padding(&labels);
    let labels: Vec<Label> = labels[..width].iter().map(|c| label(c)).collect();
    let in_label = labels.iter().any(|l| {
        matches!(
            l,
            Label::Value {
                rate_hz: Some(_),
                ..
            }
        )
    });
    let (rates, first_row) = if in_label {
        (vec![None; width], next_raw(lines, path)?)
    } else {
        (rate_row(lines, path, width)?, None)
    };
    let sensors = fill_sensors(&sensors, width);
    let columns = discover_columns(labels, &sensors, &rates, path, label_line, &application)?;
    Ok(Header {
        application,
        collection_length_s,
        columns,
        first_row,
    })
}

/// The first data row of a file without a rate row, kept to be read as data.
fn next_raw<R: BufRead>(
    lines: &mut LineReader<R>,
    path: &Path,
) -> Result<Option<(usize, Vec<u8>, bool)>, IngestError> {
    let io = |e| IngestError::file(path, ErrorKind::Io(e));
    Ok(lines
        .next_line()
        .map_err(io)?
        .map(|l| (l.no, l.text.to_vec(), l.has_newline)))
}

/// A rate cell: `Some(Some(hz))`, `Some(None)` for `-1 Hz` (a link device
/// sampled at irregular times), `None` for a blank (under a time column).
type RateCell = Option<Option<f64>>;

/// The rate row under the labels: `1925.9259 Hz` cells.
fn rate_row<R: BufRead>(
    lines: &mut LineReader<R>,
    path: &Path,
    width: usize,
) -> Result<Vec<RateCell>, IngestError> {
    let (n, cells) = row(lines, path, "rate row (`1925.9259 Hz, ...`)")?;
    (0..width)
        .map(|j| {
            let c = cells.get(j).map_or("", |c| c.trim());
            if c.is_empty() {
                return Ok(None);
            }
            let hz = c.strip_suffix("Hz").map(str::trim);
            match hz.and_then(|h| parse_f64(h.as_bytes(), false)) {
                Some(r) if r > 0.0 => Ok(Some(Some(r))),
                Some(-1.0) => Ok(Some(None)),
                _ => Err(IngestError::at(
                    path,
                    n,
                    j + 1,
                    ErrorKind::BadRate { found: c.into() },
                )),
            }
        })
        .collect()
}

/// The sensor of every column: each sensor names its first column only.
fn fill_sensors(cells: &[String], width: usize) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(width);
    for j in 0..width {
        let c = cells.get(j).map_or("", |c| c.trim());
        let prev = out.last().cloned().unwrap_or_default();
        out.push(if c.is_empty() { prev } else { c.to_string() });
    }
    out
}

/// Split `Breathing Cycle (Cycle(s))` into the name and the text of its last,
/// balanced parentheses.
fn split_parens(cell: &str) -> (&str, Option<&str>) {
    let c = cell.trim();
    if !c.ends_with(')') {
        return (c, None);
    }
    let mut depth = 0i32;
    for (i, ch) in c.char_indices().rev() {
        match ch {
            ')' => depth += 1,
            '(' => depth -= 1,
            _ => {}
        }
        if depth == 0 {
            return (c[..i].trim_end(), Some(&c[i + 1..c.len() - 1]));
        }
    }
    (c, None)
}

/// Read one Discover label: `EMG 1 (mV)`, `EMG 1 (1259Hz)` (1.4), or
/// `EMG 1 Time Series (s)`.
fn label(cell: &str) -> Label {
    let (name, inner) = split_parens(cell);
    if let Some(component) = name.strip_suffix(" Time Series") {
        return Label::Time {
            component: component.to_string(),
        };
    }
    let rate_hz = inner
        .and_then(|i| i.strip_suffix("Hz"))
        .and_then(|h| parse_f64(h.trim().as_bytes(), false));
    Label::Value {
        component: name.to_string(),
        unit: if rate_hz.is_some() {
            None
        } else {
            inner.map(str::to_string)
        },
        rate_hz,
    }
}

/// The columns of a Discover header from its labels, sensors and rates.
fn discover_columns(
    labels: Vec<Label>,
    sensors: &[String],
    rates: &[RateCell],
    path: &Path,
    line: usize,
    application: &str,
) -> Result<Vec<Column>, IngestError> {
    let mut out = Vec::with_capacity(labels.len());
    for (j, l) in labels.into_iter().enumerate() {
        let at = |why: String| IngestError::at(path, line, j + 1, ErrorKind::Other(why));
        out.push(match l {
            Label::Time { component } => Column::Time { component },
            Label::Value {
                component,
                unit,
                rate_hz,
            } => {
                let timed =
                    matches!(&out.last(), Some(Column::Time { component: c }) if *c == component);
                let timing = match (rates[j], rate_hz, timed) {
                    (Some(None), _, _) => Timing::Irregular,
                    (Some(Some(r)), _, t) | (None, Some(r), t) => Timing::Rate {
                        hz: trigno_rate(r),
                        timed: t,
                    },
                    (None, None, _) => {
                        return Err(at(format!("no rate for `{component}` in the rate row")));
                    }
                };
                let (unit, description) = match unit {
                    Some(u) => (declared_unit(&u), String::new()),
                    None => assumed_unit(&component, "mV", "G", application),
                };
                Column::Value {
                    name: format!("{}: {component}", sensors[j]),
                    component,
                    unit,
                    description,
                    timing,
                }
            }
        });
    }
    check_time_pairs(&out, path, line)?;
    Ok(out)
}

/// Every time column is followed by the signal it times.
fn check_time_pairs(columns: &[Column], path: &Path, line: usize) -> Result<(), IngestError> {
    for (j, c) in columns.iter().enumerate() {
        let Column::Time { component } = c else {
            continue;
        };
        if !matches!(columns.get(j + 1), Some(Column::Value { component: v, .. }) if v == component)
        {
            return Err(IngestError::at(
                path,
                line,
                j + 1,
                ErrorKind::Other(format!(
                    "the time column of `{component}` is not followed by its signal"
                )),
            ));
        }
    }
    Ok(())
}

/// The header of an EMGworks export: `X[s]` before every signal.
pub(super) fn emgworks(first: &[String], line: usize, path: &Path) -> Result<Header, IngestError> {
    let width = width_without_padding(first);
    if !width.is_multiple_of(2) {
        return Err(IngestError::at(
            path,
            line,
            width,
            ErrorKind::Other(format!(
                "`{}` has no signal after its time column",
                first[width - 1]
            )),
        ));
    }
    let mut columns = Vec::with_capacity(width);
    for (k, pair) in first[..width].chunks(2).enumerate() {
        let (time, name) = (pair[0].trim(), pair[1].trim());
        let bad = |j: usize, expected: &str, found: &str| {
            IngestError::at(
                path,
                line,
                2 * k + j + 1,
                ErrorKind::Other(format!(
                    "expected {expected}, found `{}`",
                    crate::format::echo(found)
                )),
            )
        };
        if time != "X[s]" {
            return Err(bad(0, "the time column `X[s]`", time));
        }
        let Some((_, component)) = name.rsplit_once(": ") else {
            return Err(bad(1, "a signal named `sensor: signal`", name));
        };
        let (unit, description) = assumed_unit(component, "V", "g", "EMGworks");
        columns.push(Column::Time {
            component: component.to_string(),
        });
        columns.push(Column::Value {
            name: name.to_string(),
            component: component.to_string(),
            unit,
            description,
            timing: Timing::FromTimes,
        });
    }
    Ok(Header {
        application: "EMGworks".into(),
        collection_length_s: None,
        columns,
        first_row: None,
    })
}

/// The Trigno base station sends its samples in 13.5 ms frames, an integer
/// number of samples per frame, so every Trigno rate is k / 13.5 ms
/// (1925.9259 Hz = 26 per frame, 74.0741 Hz = 1). Exports print the rate
/// rounded (`1259Hz` in Discover 1.4, 4 decimals later, a time column to
/// 7 digits): a rate within 0.5 Hz of the grid is read as the grid's; any
/// other is kept as written (fact: the `delsys` Python package, Namburi,
/// snaps the same way).
pub fn trigno_rate(written_hz: f64) -> f64 {
    const FRAME_S: f64 = 0.0135;
    let k = (written_hz * FRAME_S).round();
    let grid = k / FRAME_S;
    if k >= 1.0 && (grid - written_hz).abs() <= 0.5 {
        grid
    } else {
        written_hz
    }
}

/// A declared unit: one spinelab converts, else kept as written (`G`,
/// `BrPM`: not EMG, so nothing downstream reads them as volts).
fn declared_unit(u: &str) -> Unit {
    parse_unit(u).unwrap_or_else(|| Unit {
        quantity: Quantity::Other,
        declared: u.trim().to_string(),
        to_si: 1.0,
    })
}

/// The unit of a signal whose file gives none, by its kind (the first word
/// of `EMG 1`, `ACC.X 1`): EMG and EKG in `emg`, accelerations in `acc`,
/// gyroscopes in deg/s, analog inputs in V, anything else kept as written.
/// The description says it was assumed; the module docs give the evidence.
fn assumed_unit(component: &str, emg: &str, acc: &str, application: &str) -> (Unit, String) {
    let kind = component
        .split([' ', '.'])
        .next()
        .unwrap_or("")
        .to_ascii_uppercase();
    let u = match kind.as_str() {
        "EMG" | "EKG" => emg,
        "ACC" => acc,
        "GYRO" => "deg/s",
        "ANALOG" => "V",
        _ => "",
    };
    let description = if u.is_empty() {
        format!("{application} gives no unit; kept as written")
    } else {
        format!("{application} gives no unit; {u} assumed for {kind}")
    };
    (declared_unit(u), description)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_snap_to_the_trigno_frame_only_when_close() {
        assert_eq!(trigno_rate(1259.0), 17.0 / 0.0135);
        assert_eq!(trigno_rate(1925.9259), 26.0 / 0.0135);
        assert_eq!(trigno_rate(74.0741), 1.0 / 0.0135);
        assert_eq!(trigno_rate(2000.0), 2000.0);
        assert_eq!(trigno_rate(10.0), 10.0);
    }

    #[test]
    fn labels_split_their_last_balanced_parentheses() {
        assert_eq!(
            split_parens("Breathing Cycle (Cycle(s))"),
            ("Breathing Cycle", Some("Cycle(s)"))
        );
        assert_eq!(
            split_parens("Ambient Pressure ()"),
            ("Ambient Pressure", Some(""))
        );
        assert_eq!(split_parens("EMG 1"), ("EMG 1", None));
        assert!(matches!(
            label("EMG 1 (1259Hz)"),
            Label::Value { unit: None, rate_hz: Some(r), .. } if r == 1259.0
        ));
        assert!(matches!(
            label("ACC X Time Series (s)"),
            Label::Time { component } if component == "ACC X"
        ));
    }

    #[test]
    fn missing_units_are_assumed_by_kind_and_said() {
        let (u, d) = assumed_unit("EMG 1", "mV", "G", "Trigno Discover (1.4.2)");
        assert_eq!((u.quantity, u.to_si), (Quantity::Voltage, 1e-3));
        assert_eq!(
            d,
            "Trigno Discover (1.4.2) gives no unit; mV assumed for EMG"
        );
        let (u, _) = assumed_unit("ACC.X 1", "V", "g", "EMGworks");
        assert_eq!((u.quantity, u.declared.as_str()), (Quantity::Other, "g"));
        let (u, d) = assumed_unit("FSR.A 9", "V", "g", "EMGworks");
        assert_eq!(u.declared, "");
        assert!(d.contains("kept as written"), "{d}");
    }
}
