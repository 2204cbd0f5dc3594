//! ULog topics into NumPy arrays, read by PX4's own Rust parser (crate `px4-ulog`): one pass
//! over the file that keeps only the requested fields of the requested topics and instances.
//! pyulog's pure-Python framing took 4.6 s of a one-hour replay's 5.1 s and looped for ever on
//! a corrupt definitions section; this takes a fraction of a second and ends on any input.

use crate::numbers::Number;
use numpy::PyArray1;
use numpy::ndarray::Array1;
use px4_ulog::stream_parser::model::{
    Completeness, DataMessage, FlattenedFieldType, FlattenedFormat, ParameterMessage,
};
use px4_ulog::stream_parser::{Message, SimpleCallbackResult, read_file_with_simple_callback};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Where one requested field sits in its topic's messages.
#[derive(Clone, Copy)]
struct Slot {
    offset: usize,
    kind: Kind,
}

/// A field's type: a number, or a bool read as 0 or 1.
#[derive(Clone, Copy)]
enum Kind {
    Number(Number),
    Bool,
}

impl Kind {
    fn of(t: &FlattenedFieldType) -> Option<Self> {
        Some(Self::Number(match t {
            FlattenedFieldType::Int8 => Number::I8,
            FlattenedFieldType::UInt8 => Number::U8,
            FlattenedFieldType::Int16 => Number::I16,
            FlattenedFieldType::UInt16 => Number::U16,
            FlattenedFieldType::Int32 => Number::I32,
            FlattenedFieldType::UInt32 => Number::U32,
            FlattenedFieldType::Int64 => Number::I64,
            FlattenedFieldType::UInt64 => Number::U64,
            FlattenedFieldType::Float => Number::F32,
            FlattenedFieldType::Double => Number::F64,
            FlattenedFieldType::Bool => return Some(Self::Bool),
            FlattenedFieldType::Char => return None,
        }))
    }

    /// The value at the start of `b` as f64, or None if `b` is too short (a record shorter
    /// than its format says).
    fn read(self, b: &[u8]) -> Option<f64> {
        match self {
            Self::Number(n) => n.read(b),
            Self::Bool => Some(f64::from(u8::from(*b.first()? != 0))),
        }
    }
}

/// Columns being filled for one topic: the requested fields its format has.
struct Columns {
    slots: Vec<(String, Slot)>,
    values: Vec<Vec<f64>>,
}

impl Columns {
    fn new(format: &FlattenedFormat, wanted: &[String]) -> Self {
        let slots: Vec<(String, Slot)> = wanted
            .iter()
            .filter_map(|name| {
                let f = format
                    .field_iter()
                    .find(|f| f.flattened_field_name == *name)?;
                let kind = Kind::of(&f.field_type)?;
                Some((
                    name.clone(),
                    Slot {
                        offset: usize::from(f.offset),
                        kind,
                    },
                ))
            })
            .collect();
        let values = vec![Vec::new(); slots.len()];
        Self { slots, values }
    }

    /// Appends one record; a record too short for a field is dropped whole (counted).
    fn push(&mut self, data: &[u8]) -> bool {
        let mut row = [0.0; 64];
        if self.slots.len() > row.len() {
            return false;
        }
        for (k, (_, s)) in self.slots.iter().enumerate() {
            match data.get(s.offset..).and_then(|b| s.kind.read(b)) {
                Some(v) => row[k] = v,
                None => return false,
            }
        }
        for (column, v) in self.values.iter_mut().zip(row) {
            column.push(v);
        }
        true
    }
}

thread_local! {
    /// Set while this thread parses a log: its panic is a corrupt file, reported as a
    /// ValueError, not a crash report on stderr.
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Installs, once per process, a panic hook that stays silent on a thread parsing a log and
/// defers to the previous hook everywhere else. Swapping the global hook around each read
/// instead would race between threads (Dask workers read logs in parallel) and could leave
/// every later panic silent.
fn install_quiet_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
}

/// What one read found.
#[derive(Default)]
struct Found {
    topics: HashMap<String, Columns>,
    parameters: Vec<(String, f64)>,
    short_records: u64,
}

fn collect(path: &str, wanted: &HashMap<String, Vec<String>>) -> Result<(Found, String), String> {
    let mut found = Found::default();
    let mut on_message = |m: &Message| {
        match m {
            Message::Data(d) => take_data(&mut found, wanted, d),
            Message::ParameterMessage(p) => {
                // The first value of each name is its initial one (in-flight changes come
                // later), as pyulog's `initial_parameters`.
                let (name, value) = match p {
                    ParameterMessage::Float(n, v, _) => (*n, f64::from(*v)),
                    ParameterMessage::Int32(n, v, _) => (*n, f64::from(*v)),
                };
                if !found.parameters.iter().any(|(k, _)| k == name) {
                    found.parameters.push((name.to_string(), value));
                }
            }
            _ => {}
        }
        SimpleCallbackResult::KeepReading
    };
    let completeness =
        read_file_with_simple_callback(path, &mut on_message).map_err(|e| reason(&e))?;
    let how = match completeness {
        Completeness::Complete => String::new(),
        Completeness::Truncated => "truncated inside a message".to_string(),
        Completeness::MalformedRecord(why) => format!("malformed record ({why})"),
    };
    Ok((found, how))
}

/// The parser's reason in words: it reports a parse error as an I/O error whose text is the
/// `Debug` form of its `UlogParseError`, whose `description` is what a user should read.
fn reason(e: &std::io::Error) -> String {
    let text = e.to_string();
    let description = text
        .split_once("description: \"")
        .and_then(|(_, rest)| rest.rsplit_once('"'))
        .map(|(d, _)| d.to_string());
    description.unwrap_or(text)
}

fn take_data(found: &mut Found, wanted: &HashMap<String, Vec<String>>, d: &DataMessage<'_>) {
    let name = d.flattened_format.message_name();
    // Instance 0 under its topic's name, instance n under "name/n".
    let key = match d.multi_id.value() {
        0 => std::borrow::Cow::Borrowed(name),
        n => std::borrow::Cow::Owned(format!("{name}/{n}")),
    };
    let Some(fields) = wanted.get(key.as_ref()) else {
        return;
    };
    let columns = found
        .topics
        .entry(key.into_owned())
        .or_insert_with(|| Columns::new(d.flattened_format, fields));
    if !columns.push(d.data) {
        found.short_records += 1;
    }
}

/// Reads each topic of `topics` (name → field names, flattened as pyulog names them, e.g.
/// `gyro_rad[0]`; a name is instance 0, `name/n` its instance n) from the ULog at `path`. Returns `(data, parameters, problem,
/// short_records)`: `data[topic][field]` a float64 array for every topic present and every
/// field its format has (a missing field is absent, for the caller to name), `parameters` the
/// logged parameters, `problem` "" for a clean end or why the read stopped early (the valid
/// prefix is kept), `short_records` how many records were too short for their format. A
/// header or definitions section that cannot be parsed is a ValueError.
#[pyfunction]
pub fn read_ulog_topics<'py>(
    py: Python<'py>,
    path: &str,
    topics: HashMap<String, Vec<String>>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>, String, u64)> {
    // The parser slices by lengths the file states; on a corrupt file that may panic. It is
    // caught here and becomes the same ValueError as any other corruption.
    let result = py.detach(|| {
        install_quiet_hook();
        QUIET.with(|q| q.set(true));
        let r = catch_unwind(AssertUnwindSafe(|| collect(path, &topics)));
        QUIET.with(|q| q.set(false));
        r
    });
    let (found, problem) = match result {
        Ok(Ok(r)) => r,
        Ok(Err(why)) => return Err(PyValueError::new_err(why)),
        Err(_) => {
            return Err(PyValueError::new_err(
                "corrupt ULog: a record's stated length runs past its data",
            ));
        }
    };
    let data = PyDict::new(py);
    for (topic, columns) in found.topics {
        let fields = PyDict::new(py);
        for ((name, _), values) in columns.slots.into_iter().zip(columns.values) {
            fields.set_item(name, PyArray1::from_owned_array(py, Array1::from(values)))?;
        }
        data.set_item(topic, fields)?;
    }
    let parameters = PyDict::new(py);
    for (k, v) in found.parameters {
        parameters.set_item(k, v)?;
    }
    Ok((data, parameters, problem, found.short_records))
}
