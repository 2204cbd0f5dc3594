//! ArduPilot DataFlash logs (`.bin`) into NumPy columns: one pass over the file that decodes
//! only the requested message types, framed exactly as pymavlink's `DFReader_binary` frames
//! them (so the values and the recovery from corrupt bytes are the same as pymavlink's).
//!
//! The format (ArduPilot `libraries/AP_Logger/LogStructure.h`): every message is `0xA3 0x95`,
//! a type byte and a fixed-length body; `FMT` messages (type 128) define each type's name,
//! length (header included), field format characters and column names. The crate
//! `ardupilot-binlog` reads this too, but allocates one entry per message and resynchronises
//! after corrupt bytes differently from pymavlink (it gives up after 256 bad headers), so it
//! could neither reach a columnar reader's speed nor match pymavlink on damaged logs.

use crate::numbers::Number;
use numpy::PyArray1;
use numpy::ndarray::Array1;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::{HashMap, HashSet};
use std::panic::{AssertUnwindSafe, catch_unwind};

const HEAD1: u8 = 0xA3;
const HEAD2: u8 = 0x95;
const FMT_TYPE: u8 = 128;
/// FMT's body: type, length, name (4), format (16), columns (64).
const FMT_BODY: usize = 86;
/// pymavlink treats a decoding failure this close to the end as the end (logs often end in
/// garbage) rather than as corruption to skip.
const END_GARBAGE: usize = 528;

/// One field's type.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Number(Number),
    /// An integer scaled by pymavlink as `v / (1 / scale)`.
    Scaled(Number, f64),
    /// Text or an array: skipped.
    Bytes(usize),
}

impl Kind {
    /// The format character's type (pymavlink `DFReader.FORMAT_TO_STRUCT`), or `None` for a
    /// character pymavlink does not know either.
    fn of(c: u8) -> Option<Self> {
        use Number::{F16, F32, F64, I8, I16, I32, I64, U8, U16, U32, U64};
        Some(match c {
            b'b' | b'M' => Self::Number(I8),
            b'B' => Self::Number(U8),
            b'h' => Self::Number(I16),
            b'H' => Self::Number(U16),
            b'i' => Self::Number(I32),
            b'I' => Self::Number(U32),
            b'q' => Self::Number(I64),
            b'Q' => Self::Number(U64),
            b'g' => Self::Number(F16),
            b'f' => Self::Number(F32),
            b'd' => Self::Number(F64),
            b'c' => Self::Scaled(I16, 0.01),
            b'C' => Self::Scaled(U16, 0.01),
            b'e' => Self::Scaled(I32, 0.01),
            b'E' => Self::Scaled(U32, 0.01),
            b'L' => Self::Scaled(I32, 1.0e-7),
            b'n' => Self::Bytes(4),
            b'N' => Self::Bytes(16),
            b'Z' | b'a' => Self::Bytes(64),
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::Number(n) | Self::Scaled(n, _) => n.size(),
            Self::Bytes(n) => n,
        }
    }

    /// The value at the start of `b` as pymavlink's `float(...)` of it; `b` holds the field
    /// (a body's length is checked against its format before any field is read).
    fn read(self, b: &[u8]) -> f64 {
        match self {
            Self::Number(n) => n.read(b).unwrap_or(f64::NAN),
            // pymavlink divides by 1/scale "for floating point accuracy"; the same operations
            // give the same double.
            Self::Scaled(n, scale) => n.read(b).map_or(f64::NAN, |v| v / (1.0 / scale)),
            Self::Bytes(_) => f64::NAN,
        }
    }
}

/// A message type as its FMT defines it.
struct Format {
    name: String,
    /// Length with the 3-byte header.
    length: usize,
    /// The body's size by its format characters (pymavlink's `struct` size).
    body: usize,
    /// Column name, kind and byte offset in the body of every field.
    fields: Vec<(String, Kind, usize)>,
}

impl Format {
    fn fmt() -> Self {
        Self::parse(89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")
            .expect("FMT's own format is valid")
    }

    /// The format of a FMT's fields, or `None` for an unknown format character (pymavlink
    /// refuses such a FMT too).
    fn parse(length: usize, name: &str, format: &str, columns: &str) -> Option<Self> {
        let mut fields = Vec::new();
        let mut offset = 0;
        let names: Vec<&str> = columns.split(',').collect();
        for (k, c) in format.bytes().enumerate() {
            let kind = Kind::of(c)?;
            let column = names.get(k).copied().unwrap_or("").to_string();
            fields.push((column, kind, offset));
            offset += kind.size();
        }
        Some(Self {
            name: name.to_string(),
            length,
            body: offset,
            fields,
        })
    }
}

/// Text up to its first NUL, as pymavlink's `null_term` of the UTF-8 (else Latin-1) bytes.
fn text(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    match std::str::from_utf8(&b[..end]) {
        Ok(s) => s.to_string(),
        Err(_) => b[..end].iter().map(|&c| char::from(c)).collect(),
    }
}

/// The columns of one wanted message type, in log order.
struct Table {
    /// For every numeric field: its name, kind and offset.
    numeric: Vec<(String, Kind, usize)>,
    values: Vec<Vec<f64>>,
}

/// What a read found.
#[derive(Default)]
struct Found {
    tables: HashMap<String, Table>,
    /// `PARM` values by name, the last of each, in first-seen order.
    parameters: Vec<(String, f64)>,
    /// Bytes after the last whole message (pymavlink's `remaining` at the end).
    trailing: usize,
    /// Bytes skipped because no known message started there.
    skipped: usize,
}

/// What becomes of a message type's messages.
#[derive(Clone)]
enum Route {
    Skip,
    Parameter,
    /// Into the table of this name.
    Table(String),
}

impl Route {
    /// The route of a newly defined type, with its table made ready. A type redefined with
    /// other numeric columns than its table has is skipped from then on.
    fn of(f: &Format, wanted: &HashSet<String>, tables: &mut HashMap<String, Table>) -> Self {
        if f.name == "PARM" {
            return Self::Parameter;
        }
        if !wanted.contains(&f.name) {
            return Self::Skip;
        }
        let numeric: Vec<_> = f
            .fields
            .iter()
            .filter(|(_, k, _)| !matches!(k, Kind::Bytes(_)))
            .cloned()
            .collect();
        let table = tables.entry(f.name.clone()).or_insert_with(|| Table {
            values: vec![Vec::new(); numeric.len()],
            numeric: numeric.clone(),
        });
        let same = table.numeric.len() == numeric.len()
            && table.numeric.iter().zip(&numeric).all(|(a, b)| a.0 == b.0);
        if !same {
            return Self::Skip;
        }
        table.numeric = numeric;
        Self::Table(f.name.clone())
    }
}

/// Frames `data` as pymavlink's `DFReader_binary._parse_next` does and keeps the wanted types:
/// a message starts at a header whose type is defined, anything else is skipped a byte at a
/// time; a message cut by the end of the file ends the read; a body whose length disagrees
/// with its format is skipped after its header (near the end, it ends the read).
fn scan(data: &[u8], wanted: &HashSet<String>) -> Found {
    let mut formats: Vec<Option<Format>> = (0..256).map(|_| None).collect();
    formats[usize::from(FMT_TYPE)] = Some(Format::fmt());
    let mut routes: Vec<Route> = vec![Route::Skip; 256];
    let mut found = Found::default();
    let mut offset = 0usize;
    loop {
        let kind = loop {
            if data.len() - offset < 3 {
                found.trailing = data.len() - offset;
                return found;
            }
            let (h1, h2, t) = (data[offset], data[offset + 1], data[offset + 2]);
            if h1 == HEAD1 && h2 == HEAD2 && formats[usize::from(t)].is_some() {
                break usize::from(t);
            }
            found.skipped += 1;
            offset += 1;
        };
        offset += 3;
        let remaining = data.len() - offset;
        let f = formats[kind].as_ref().expect("a known type");
        let body_len = f.length.saturating_sub(3);
        if remaining < body_len {
            found.trailing = remaining;
            return found;
        }
        if f.length < 3 || body_len != f.body {
            if remaining < END_GARBAGE {
                found.trailing = remaining;
                return found;
            }
            continue;
        }
        let body = &data[offset..offset + body_len];
        if kind == usize::from(FMT_TYPE) {
            if body.len() < FMT_BODY {
                // FMT itself redefined shorter by a corrupt FMT: nothing to read a type from.
                continue;
            }
            let id = usize::from(body[0]);
            let (name, format, columns) =
                (text(&body[2..6]), text(&body[6..22]), text(&body[22..86]));
            let Some(new) = Format::parse(usize::from(body[1]), &name, &format, &columns) else {
                // pymavlink drops a FMT it cannot use and resumes after its header.
                continue;
            };
            routes[id] = Route::of(&new, wanted, &mut found.tables);
            formats[id] = Some(new);
        } else {
            match &routes[kind] {
                Route::Skip => {}
                Route::Parameter => take_parameter(&mut found.parameters, f, body),
                Route::Table(name) => {
                    let table = found.tables.get_mut(name).expect("a routed table");
                    for (column, (_, k, at)) in table.values.iter_mut().zip(&table.numeric) {
                        column.push(k.read(&body[*at..]));
                    }
                }
            }
        }
        offset += body_len;
    }
}

/// A `PARM` message's name and value into `parameters` (the last value of each name).
fn take_parameter(parameters: &mut Vec<(String, f64)>, f: &Format, body: &[u8]) {
    let field = |name: &str| f.fields.iter().find(|(c, _, _)| c == name);
    let (Some((_, Kind::Bytes(n), at)), Some((_, value_kind, value_at))) =
        (field("Name"), field("Value"))
    else {
        return;
    };
    let name = text(&body[*at..*at + *n]);
    let value = value_kind.read(&body[*value_at..]);
    match parameters.iter_mut().find(|(k, _)| *k == name) {
        Some(slot) => slot.1 = value,
        None => parameters.push((name, value)),
    }
}

/// Reads the message types `messages` of the DataFlash log at `path`. Returns `(data,
/// parameters, trailing, skipped)`: `data[type][column]` a float64 array of every numeric
/// field (text and arrays left out) for every requested type the log defines, in log order;
/// `parameters` the last `PARM` value of each name; `trailing` the bytes after the last whole
/// message; `skipped` the bytes where no known message started (corruption). An unreadable
/// file is an OSError, a log the framing cannot follow a ValueError.
#[pyfunction]
pub fn read_dataflash_messages<'py>(
    py: Python<'py>,
    path: &str,
    messages: Vec<String>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>, usize, usize)> {
    let wanted: HashSet<String> = messages.into_iter().collect();
    let data = py
        .detach(|| std::fs::read(path))
        .map_err(|e| PyOSError::new_err(format!("{path}: {e}")))?;
    // Every slice is bounded by the lengths checked before it; a panic on some input no test
    // has seen still becomes an error, never an abort across the FFI.
    let found = py
        .detach(|| catch_unwind(AssertUnwindSafe(|| scan(&data, &wanted))))
        .map_err(|_| PyValueError::new_err(format!("{path}: corrupt DataFlash log")))?;
    let data = PyDict::new(py);
    for (name, table) in found.tables {
        if table.values.first().is_some_and(Vec::is_empty) {
            continue;
        }
        let fields = PyDict::new(py);
        for ((column, _, _), values) in table.numeric.into_iter().zip(table.values) {
            fields.set_item(column, PyArray1::from_owned_array(py, Array1::from(values)))?;
        }
        data.set_item(name, fields)?;
    }
    let parameters = PyDict::new(py);
    for (k, v) in found.parameters {
        parameters.set_item(k, v)?;
    }
    Ok((data, parameters, found.trailing, found.skipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(kind: u8, body: &[u8]) -> Vec<u8> {
        let mut m = vec![HEAD1, HEAD2, kind];
        m.extend_from_slice(body);
        m
    }

    fn fmt(id: u8, name: &str, format: &str, columns: &str) -> Vec<u8> {
        let size: usize = format.bytes().map(|c| Kind::of(c).unwrap().size()).sum();
        let mut body = vec![id, u8::try_from(size + 3).unwrap()];
        let mut pad = |s: &str, n: usize| {
            let mut b = s.as_bytes().to_vec();
            b.resize(n, 0);
            body.extend_from_slice(&b);
        };
        pad(name, 4);
        pad(format, 16);
        pad(columns, 64);
        message(FMT_TYPE, &body)
    }

    #[test]
    fn decodes_scaled_fields_and_skips_corrupt_bytes_as_pymavlink() {
        let mut log = fmt(129, "ATT", "QcL", "TimeUS,Roll,Lat");
        let mut body = 7u64.to_le_bytes().to_vec();
        body.extend_from_slice(&(-1234i16).to_le_bytes());
        body.extend_from_slice(&473_977_000i32.to_le_bytes());
        log.extend_from_slice(&[1, 2, 3]); // corrupt
        log.extend(message(129, &body));
        log.extend_from_slice(&[HEAD1, HEAD2, 129, 0]); // cut inside a message
        let found = scan(&log, &HashSet::from(["ATT".to_string()]));
        let t = &found.tables["ATT"];
        assert_eq!(t.values[0], vec![7.0]);
        assert_eq!(t.values[1], vec![-1234.0 / (1.0 / 0.01)]);
        assert_eq!(t.values[2], vec![473_977_000.0 / (1.0 / 1.0e-7)]);
        assert_eq!(found.skipped, 3);
        assert_eq!(found.trailing, 1);
    }

    #[test]
    fn a_fmt_redefining_fmt_shorter_is_survived() {
        let mut log = fmt(FMT_TYPE, "FMT", "BB", "Type,Length");
        log.extend(message(FMT_TYPE, &[1, 2]));
        log.extend(fmt(129, "ATT", "Q", "TimeUS"));
        let found = scan(&log, &HashSet::from(["ATT".to_string()]));
        assert!(found.tables.is_empty());
    }
}
