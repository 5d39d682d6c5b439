//! Recorded ball flights: the JSON layout of the group's recordings (`{"ob": [[x, y, z, vx,
//! vy, vz], ...]}`, one row every 10 ms, table frame), read with the tail where tracking was
//! lost dropped.

use super::ball::BallState;
use crate::data::{ColumnData, Table};

/// The recordings' sampling period (s): 100 Hz.
pub const FLIGHT_PERIOD: f64 = 0.01;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FlightError {
    #[error("not a ball flight: {0}")]
    Json(String),
    #[error("sample {row}: {count} numbers, a ball state needs 6 (x, y, z, vx, vy, vz)")]
    Width { row: usize, count: usize },
    #[error("sample {row}: {what} is not finite")]
    NotFinite { row: usize, what: &'static str },
    #[error("{0} samples before tracking is lost or the ball jumps; a flight needs at least 10")]
    TooShort(usize),
}

/// One recorded flight: the ball's state every [`FLIGHT_PERIOD`] from its first sample.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedFlight {
    pub states: Vec<BallState>,
    /// Samples dropped at the end, where tracking was lost (all velocities zero).
    pub dropped: usize,
    /// Samples dropped around jumps of the position (more than [`MAX_SAMPLE_STEP`] from one
    /// sample to the next: samples missing from the recording): the longest run without a
    /// jump is kept.
    pub skipped: usize,
}

/// The largest plausible step of the ball between two samples (m): 25 m/s for 10 ms, far
/// beyond an incoming ball's 4-8 m/s.
pub const MAX_SAMPLE_STEP: f64 = 0.25;

/// Reads a flight in the recordings' JSON layout.
pub fn parse_flight_json(text: &str) -> Result<RecordedFlight, FlightError> {
    #[derive(serde::Deserialize)]
    struct Raw {
        ob: Vec<Vec<f64>>,
    }
    let raw: Raw = serde_json::from_str(text).map_err(|e| FlightError::Json(e.to_string()))?;
    let mut rows = Vec::with_capacity(raw.ob.len());
    for (row, r) in raw.ob.iter().enumerate() {
        let r: [f64; 6] = r.as_slice().try_into().map_err(|_| FlightError::Width {
            row,
            count: r.len(),
        })?;
        rows.push(r);
    }
    flight_from_rows(&rows)
}

/// A flight from its samples `[x, y, z, vx, vy, vz]` (every [`FLIGHT_PERIOD`]): every value
/// finite, the tail where tracking was lost dropped, at least 10 samples left.
pub fn flight_from_rows(rows: &[[f64; 6]]) -> Result<RecordedFlight, FlightError> {
    const NAMES: [&str; 6] = ["x", "y", "z", "vx", "vy", "vz"];
    let mut states = Vec::with_capacity(rows.len());
    for (row, r) in rows.iter().enumerate() {
        if let Some(i) = r.iter().position(|v| !v.is_finite()) {
            return Err(FlightError::NotFinite {
                row,
                what: NAMES[i],
            });
        }
        states.push(BallState {
            p: [r[0], r[1], r[2]],
            v: [r[3], r[4], r[5]],
        });
    }
    // Lost tracking: the vision system reports the last position with zero velocity.
    let kept = states
        .iter()
        .rposition(|s| s.v != [0.0; 3])
        .map_or(0, |i| i + 1);
    let dropped = states.len() - kept;
    states.truncate(kept);
    // The longest run without a jump.
    let (mut best, mut start) = (0..0, 0);
    for k in 1..=states.len() {
        let jump = k < states.len() && {
            let (a, b) = (&states[k - 1].p, &states[k].p);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
                > MAX_SAMPLE_STEP
        };
        if jump || k == states.len() {
            if k - start > best.len() {
                best = start..k;
            }
            start = k;
        }
    }
    let skipped = states.len() - best.len();
    let states: Vec<BallState> = states[best].to_vec();
    if states.len() < 10 {
        return Err(FlightError::TooShort(states.len()));
    }
    Ok(RecordedFlight {
        states,
        dropped,
        skipped,
    })
}

/// The ball table's columns after `t` (datasets/README.md): the ball's centre (m) and
/// velocity (m/s) in the table frame.
pub const BALL_COLUMNS: [&str; 6] = [
    "ball_x", "ball_y", "ball_z", "ball_vx", "ball_vy", "ball_vz",
];
/// The ball table's optional flight label: a flight is a run of rows with one label.
pub const FLIGHT_COLUMN: &str = "flight";

/// Why a table is not a ball table.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BallTableError {
    #[error("no f64 column `{0}`: a ball table has t, ball_x, ball_y, ball_z, ball_vx, ball_vy, ball_vz (f64) and optionally flight (integer)")]
    Missing(&'static str),
    #[error("column `flight` must hold whole numbers (the flight's label)")]
    FlightLabel,
    #[error("the table has no rows")]
    Empty,
    #[error("flight {flight} (rows {first}..): {source}")]
    Flight {
        flight: i64,
        first: usize,
        source: FlightError,
    },
    #[error("flight {flight}: `t` does not step by 0.01 s at row {row} ({prev} then {next}); flights are sampled at 100 Hz")]
    Period {
        flight: i64,
        row: usize,
        prev: f64,
        next: f64,
    },
}

/// The `flight` labels of a ball table, if it has them: integers (i64, u32, or f64 holding
/// whole numbers, as CSV gives them).
pub fn flight_labels(table: &Table) -> Result<Option<Vec<i64>>, BallTableError> {
    Ok(match table.column(FLIGHT_COLUMN).map(|c| &c.data) {
        None => None,
        Some(ColumnData::I64(v)) => Some(v.clone()),
        Some(ColumnData::U32(v)) => Some(v.iter().map(|&x| i64::from(x)).collect()),
        Some(ColumnData::F64(v)) if v.iter().all(|x| x.fract() == 0.0 && x.abs() < 9e15) => {
            Some(v.iter().map(|&x| x as i64).collect())
        }
        Some(_) => return Err(BallTableError::FlightLabel),
    })
}

/// The flights of a ball table, in the order of their rows: each run of rows with one
/// `flight` label is a flight (the whole table without the column), its `t` stepping by
/// [`FLIGHT_PERIOD`] (within 1 %).
pub fn flights_from_table(table: &Table) -> Result<Vec<RecordedFlight>, BallTableError> {
    let t = table.f64("t").ok_or(BallTableError::Missing("t"))?;
    let mut cols = Vec::with_capacity(6);
    for name in BALL_COLUMNS {
        cols.push(table.f64(name).ok_or(BallTableError::Missing(name))?);
    }
    let labels = flight_labels(table)?.unwrap_or_else(|| vec![0; t.len()]);
    if t.is_empty() {
        return Err(BallTableError::Empty);
    }
    let mut flights = Vec::new();
    let mut first = 0;
    while first < t.len() {
        let flight = labels[first];
        let end = (first..t.len())
            .find(|&i| labels[i] != flight)
            .unwrap_or(t.len());
        for row in first + 1..end {
            let step = t[row] - t[row - 1];
            let on_time = (step - FLIGHT_PERIOD).abs() <= 0.01 * FLIGHT_PERIOD;
            if !on_time {
                return Err(BallTableError::Period {
                    flight,
                    row,
                    prev: t[row - 1],
                    next: t[row],
                });
            }
        }
        let rows: Vec<[f64; 6]> = (first..end)
            .map(|i| std::array::from_fn(|c| cols[c][i]))
            .collect();
        let f = flight_from_rows(&rows).map_err(|source| BallTableError::Flight {
            flight,
            first,
            source,
        })?;
        flights.push(f);
        first = end;
    }
    Ok(flights)
}

/// Flights as a ball table: `t` from 0 in each flight, the ball's columns, and `flight`
/// (u32, the flight's index) when there is more than one.
pub fn flights_to_table(flights: &[&[BallState]]) -> Table {
    let mut table = Table::new();
    let n: usize = flights.iter().map(|f| f.len()).sum();
    let mut t = Vec::with_capacity(n);
    let mut label = Vec::with_capacity(n);
    let mut cols: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(n)).collect();
    for (i, f) in flights.iter().enumerate() {
        for (k, s) in f.iter().enumerate() {
            t.push(k as f64 * FLIGHT_PERIOD);
            label.push(i as u32);
            for c in 0..3 {
                cols[c].push(s.p[c]);
                cols[3 + c].push(s.v[c]);
            }
        }
    }
    table.set("t", ColumnData::F64(t));
    for (name, c) in BALL_COLUMNS.iter().zip(cols) {
        table.set(name, ColumnData::F64(c));
    }
    if flights.len() > 1 {
        table.set(FLIGHT_COLUMN, ColumnData::U32(label));
    }
    table
}

/// A flight file that could not be read, with its path.
#[derive(Debug, thiserror::Error)]
pub enum FlightFileError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Flight { path: String, source: FlightError },
    #[error("{path}: no *.json flights in this folder")]
    NoFlights { path: String },
    #[error("{path}: {source}")]
    Table {
        path: String,
        source: BallTableError,
    },
    #[error(transparent)]
    File(#[from] crate::data::FileError),
}

/// The flights of one input, each named: a folder of JSON flights (by file name), a JSON
/// flight (by its extension, unless `format` names a table format), or a ball table in any
/// format of `crate::data` (`FILE flight L` for each label).
pub fn read_flight_set(
    path: &std::path::Path,
    format: Option<crate::data::Format>,
) -> Result<Vec<(String, RecordedFlight)>, FlightFileError> {
    let name = path.display().to_string();
    if path.is_dir() {
        let flights = read_flight_dir(path)?;
        if flights.is_empty() {
            return Err(FlightFileError::NoFlights { path: name });
        }
        return Ok(flights
            .into_iter()
            .map(|(p, f)| (p.display().to_string(), f))
            .collect());
    }
    let is_json = format.is_none()
        && path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_json {
        let text = std::fs::read_to_string(path).map_err(|source| FlightFileError::Io {
            path: name.clone(),
            source,
        })?;
        let f = parse_flight_json(&text).map_err(|source| FlightFileError::Flight {
            path: name.clone(),
            source,
        })?;
        return Ok(vec![(name, f)]);
    }
    let table = crate::data::read_table(Some(path), format)?;
    let table_error = |source| FlightFileError::Table {
        path: name.clone(),
        source,
    };
    let flights = flights_from_table(&table).map_err(table_error)?;
    let mut labels = flight_labels(&table)
        .map_err(table_error)?
        .unwrap_or_default();
    labels.dedup();
    Ok(flights
        .into_iter()
        .enumerate()
        .map(|(i, f)| {
            let label = labels
                .get(i)
                .map_or(String::new(), |l| format!(" flight {l}"));
            (format!("{name}{label}"), f)
        })
        .collect())
}

/// Every `*.json` flight in `dir`, in the order of their names, with their paths.
pub fn read_flight_dir(
    dir: &std::path::Path,
) -> Result<Vec<(std::path::PathBuf, RecordedFlight)>, FlightFileError> {
    let io = |source| FlightFileError::Io {
        path: dir.display().to_string(),
        source,
    };
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.extension().is_some_and(|e| e == "json") {
            paths.push(path);
        }
    }
    paths.sort();
    paths
        .into_iter()
        .map(|path| {
            let name = path.display().to_string();
            let text = std::fs::read_to_string(&path).map_err(|source| FlightFileError::Io {
                path: name.clone(),
                source,
            })?;
            let flight = parse_flight_json(&text)
                .map_err(|source| FlightFileError::Flight { path: name, source })?;
            Ok((path, flight))
        })
        .collect()
}

impl RecordedFlight {
    /// The index of the first bounce on the table: the lowest sample before the ball first
    /// rises 2 cm above its lowest point so far (well above the positions' noise), after
    /// the descent from its apex, if any. By the positions, not the velocities: the recorded
    /// velocities are a lagging estimate (in the shipped flights their vertical component
    /// turns 3-4 samples after the lowest position).
    pub fn first_bounce(&self) -> Option<usize> {
        const RISE: f64 = 0.02;
        let apex = self
            .states
            .iter()
            .enumerate()
            .take_while(|(i, s)| *i == 0 || s.p[2] >= self.states[i - 1].p[2] - RISE)
            .max_by(|a, b| a.1.p[2].total_cmp(&b.1.p[2]))
            .map_or(0, |(i, _)| i);
        let mut low = apex;
        for (i, s) in self.states.iter().enumerate().skip(apex) {
            if s.p[2] < self.states[low].p[2] {
                low = i;
            } else if s.p[2] > self.states[low].p[2] + RISE {
                return (low > apex).then_some(low);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flights_are_read_with_lost_tracking_dropped_and_bad_ones_refused() {
        let f = parse_flight_json(&format!(
            "{{\"ob\": [{}, [1, 2, 0.1, 0, 0, 0], [1, 2, 0.1, 0, 0, 0]]}}",
            (0..12)
                .map(|i| format!("[1, {}, 0.3, 0, -4, 0.5]", 3.0 - 0.04 * i as f64))
                .collect::<Vec<_>>()
                .join(", ")
        ))
        .unwrap();
        assert_eq!((f.states.len(), f.dropped, f.skipped), (12, 2, 0));
        assert_eq!(f.states[1].p, [1.0, 2.96, 0.3]);
        // Samples missing at the start (a jump of 0.9 m in 10 ms): the run after it is kept.
        let mut rows: Vec<[f64; 6]> = (0..14)
            .map(|i| [1.0, 2.0 - 0.04 * i as f64, 0.3, 0.0, -4.0, 0.0])
            .collect();
        rows.insert(0, [1.0, 2.9, 0.4, 0.0, -4.0, 0.0]);
        let f = flight_from_rows(&rows).unwrap();
        assert_eq!((f.states.len(), f.skipped, f.states[0].p[1]), (14, 1, 2.0));
        assert_eq!(
            parse_flight_json("{\"ob\": [[1, 2, 3]]}"),
            Err(FlightError::Width { row: 0, count: 3 })
        );
        assert!(matches!(
            parse_flight_json("[1, 2]"),
            Err(FlightError::Json(_))
        ));
        assert_eq!(
            parse_flight_json("{\"ob\": [[1, 2, 3, 0, 0, 1]]}"),
            Err(FlightError::TooShort(1))
        );
    }

    /// A folder's flights in name order, other files ignored; a bad one is an error that
    /// names its file.
    #[test]
    fn a_folder_is_read_in_name_order_and_a_bad_file_named() {
        let dir = tempfile::tempdir().unwrap();
        let row = |y: f64| format!("[1, {y}, 0.3, 0, -4, 0.5]");
        let flight = |y0: f64| {
            let rows: Vec<String> = (0..12).map(|i| row(y0 - 0.04 * i as f64)).collect();
            format!("{{\"ob\": [{}]}}", rows.join(", "))
        };
        std::fs::write(dir.path().join("b.json"), flight(2.0)).unwrap();
        std::fs::write(dir.path().join("a.json"), flight(3.0)).unwrap();
        std::fs::write(dir.path().join("notes.txt"), "not a flight").unwrap();
        let got = read_flight_dir(dir.path()).unwrap();
        assert_eq!(got.len(), 2);
        assert!(got[0].0.ends_with("a.json") && got[0].1.states[0].p[1] == 3.0);
        std::fs::write(dir.path().join("c.json"), "{\"ob\": [[1, 2]]}").unwrap();
        let err = read_flight_dir(dir.path()).unwrap_err().to_string();
        assert!(err.contains("c.json") && err.contains("2 numbers"), "{err}");
    }

    /// The 20 real flights shipped in datasets/ball-flights bounce where the table of
    /// [`Table::recorded`] (taken from the group's MuJoCo scene, not from these data) is:
    /// the lowest centre of each first bounce is within 0.5-6 cm above the surface (a
    /// ball's radius is 2 cm; at 100 Hz the lowest sample is up to about 3 cm past the
    /// contact), over the table, on the robot's half (before the net).
    #[test]
    fn the_shipped_real_flights_bounce_on_the_recorded_table() {
        use crate::world::ball::Table;
        let table = Table::recorded();
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/ball-flights");
        let mut n = 0;
        for (path, f) in read_flight_dir(&dir).unwrap() {
            let low = f.states[f.first_bounce().expect("a bounce")];
            let above = low.p[2] - table.surface;
            assert!((0.005..0.06).contains(&above), "{path:?}: {above} m above");
            assert!(
                (table.x[0]..=table.x[1]).contains(&low.p[0])
                    && (table.y[0]..table.net_y()).contains(&low.p[1]),
                "{path:?}: bounce at {:?}",
                low.p
            );
            n += 1;
        }
        assert_eq!(n, 20);
    }
}
