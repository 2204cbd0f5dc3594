//! Compiles a SensorLog into the binary: `HELISTATE_SENSOR_LOG=path.csv` (the SensorLog CSV
//! of `helistate.SensorLog.to_csv`, any recording) or, without it, 10 s of the paper's
//! manoeuvre at the peer benchmark's rates (IMU 200 Hz, inclinometers and compass 50 Hz,
//! GPS 5 Hz; seed 0). The samples are merged in time order (ties in stream order, as
//! `helistate_core::navigator::batch::run` merges them) and written as static tables: times
//! in f64, values in both f64 and f32, so that neither run converts at run time.
//!
//! It also writes the χ² gate thresholds of the paper's gate probability (`gates.rs`): the
//! firmware's core is built without `gate-quantiles`, so its configuration gives every gate
//! as a NIS threshold, computed here by the same core code the default build runs.
use helistate_sim::synthetic::{SyntheticScenario, synthetic_recording};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Stream codes, in the merge's tie order.
const STREAMS: [&str; 7] = [
    "gyro",
    "accel",
    "inclinometer",
    "compass",
    "gps",
    "gps_velocity",
    "baro",
];

struct Sample {
    t: f64,
    stream: u8,
    values: [f64; 3],
}

fn default_log() -> (String, Vec<Sample>) {
    let scenario = SyntheticScenario {
        duration: 10.0,
        gyro_rate: 200.0,
        inclinometer_rate: 50.0,
        compass_rate: 50.0,
        gps_rate: 5.0,
        ..SyntheticScenario::paper()
    };
    let r = synthetic_recording(&scenario, 0);
    let mut s = Vec::new();
    let three = |v: &[f64]| {
        [
            v[0],
            v.get(1).copied().unwrap_or(0.0),
            v.get(2).copied().unwrap_or(0.0),
        ]
    };
    for (t, v) in r.gyro_t.iter().zip(&r.gyro) {
        s.push(Sample {
            t: *t,
            stream: 0,
            values: *v,
        });
    }
    for (t, v) in r.accel_t.iter().zip(&r.accel) {
        s.push(Sample {
            t: *t,
            stream: 1,
            values: *v,
        });
    }
    for (t, v) in r.inclinometer_t.iter().zip(&r.inclinometer) {
        s.push(Sample {
            t: *t,
            stream: 2,
            values: three(v),
        });
    }
    for (t, v) in r.compass_t.iter().zip(&r.compass) {
        s.push(Sample {
            t: *t,
            stream: 3,
            values: [*v, 0.0, 0.0],
        });
    }
    for (t, v) in r.gps_t.iter().zip(&r.gps) {
        s.push(Sample {
            t: *t,
            stream: 4,
            values: *v,
        });
    }
    ("the paper's manoeuvre, 10 s, IMU 200 Hz, inclinometers and compass 50 Hz, GPS 5 Hz, seed 0".into(), s)
}

fn read_csv(path: &str) -> (String, Vec<Sample>) {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("HELISTATE_SENSOR_LOG={path}: {e}"));
    let mut s = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.starts_with("stream,") || line.trim().is_empty() {
            continue;
        }
        let cols: Vec<&str> = line.split(',').collect();
        let stream = STREAMS
            .iter()
            .position(|&name| name == cols[0])
            .unwrap_or_else(|| panic!("{path}:{}: unknown stream {:?}", n + 1, cols[0]));
        let num = |i: usize| -> f64 {
            match cols.get(i).map(|c| c.trim()) {
                None | Some("") => 0.0,
                Some(c) => c
                    .parse()
                    .unwrap_or_else(|e| panic!("{path}:{}: column {i}: {e}", n + 1)),
            }
        };
        s.push(Sample {
            t: num(1),
            stream: stream as u8,
            values: [num(2), num(3), num(4)],
        });
    }
    (path.to_string(), s)
}

fn main() {
    println!("cargo:rerun-if-env-changed=HELISTATE_SENSOR_LOG");
    let (source, mut samples) = match std::env::var("HELISTATE_SENSOR_LOG") {
        Ok(path) => {
            println!("cargo:rerun-if-changed={path}");
            read_csv(&path)
        }
        Err(_) => default_log(),
    };
    // Stable: equal times keep the stream order they were pushed in (the CSV is written
    // sorted by stream, then time).
    samples.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.stream.cmp(&b.stream)));
    let mut out = String::new();
    let n = samples.len();
    writeln!(
        out,
        "/// Where the log came from.\npub const SOURCE: &str = {source:?};"
    )
    .unwrap();
    writeln!(
        out,
        "/// Time stamps [s].\npub static TIMES: [f64; {n}] = ["
    )
    .unwrap();
    for s in &samples {
        writeln!(out, "{:?},", s.t).unwrap();
    }
    writeln!(out, "];\n/// Stream codes (0 gyro, 1 accel, 2 inclinometer, 3 compass, 4 gps, 5 gps_velocity, 6 baro).\npub static STREAMS: [u8; {n}] = [").unwrap();
    for s in &samples {
        write!(out, "{},", s.stream).unwrap();
    }
    writeln!(
        out,
        "];\n/// Values in f64.\npub static VALUES_F64: [[f64; 3]; {n}] = ["
    )
    .unwrap();
    for s in &samples {
        writeln!(
            out,
            "[{:?}, {:?}, {:?}],",
            s.values[0], s.values[1], s.values[2]
        )
        .unwrap();
    }
    writeln!(
        out,
        "];\n/// Values rounded to f32.\npub static VALUES_F32: [[f32; 3]; {n}] = ["
    )
    .unwrap();
    for s in &samples {
        let v = s.values.map(|x| x as f32);
        writeln!(out, "[{:?}, {:?}, {:?}],", v[0], v[1], v[2]).unwrap();
    }
    writeln!(out, "];").unwrap();
    let dir = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    std::fs::write(dir.join("log.rs"), out).unwrap();
    let paper = helistate_core::NavigatorConfig::paper();
    let [p, q] = [
        paper.attitude.gate_probability,
        paper.position.gate_probability,
    ];
    let attitude = helistate_core::kalman::gate_thresholds(p);
    let position = helistate_core::kalman::gate_thresholds(q);
    let gates = format!(
        "/// χ² quantiles of the paper's attitude gate probability ({p}), for 1, 2, 3 dof.\n\
         pub const ATTITUDE: [f64; 3] = {attitude:?};\n\
         /// χ² quantiles of the paper's position gate probability ({q}), for 1, 2, 3 dof.\n\
         pub const POSITION: [f64; 3] = {position:?};\n"
    );
    std::fs::write(dir.join("gates.rs"), gates).unwrap();
}
