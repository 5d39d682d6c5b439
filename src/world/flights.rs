//! Recorded ball flights: the JSON layout of the group's recordings (`{"ob": [[x, y, z, vx,
//! vy, vz], ...]}`, one row every 10 ms, table frame), read with the tail where tracking was
//! lost dropped.

use super::ball::BallState;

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
    #[error("{0} samples before tracking is lost; a flight needs at least 10")]
    TooShort(usize),
}

/// One recorded flight: the ball's state every [`FLIGHT_PERIOD`] from its first sample.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedFlight {
    pub states: Vec<BallState>,
    /// Samples dropped at the end, where tracking was lost (all velocities zero).
    pub dropped: usize,
}

/// Reads a flight in the recordings' JSON layout.
pub fn parse_flight_json(text: &str) -> Result<RecordedFlight, FlightError> {
    #[derive(serde::Deserialize)]
    struct Raw {
        ob: Vec<Vec<f64>>,
    }
    let raw: Raw = serde_json::from_str(text).map_err(|e| FlightError::Json(e.to_string()))?;
    const NAMES: [&str; 6] = ["x", "y", "z", "vx", "vy", "vz"];
    let mut states = Vec::with_capacity(raw.ob.len());
    for (row, r) in raw.ob.iter().enumerate() {
        if r.len() != 6 {
            return Err(FlightError::Width {
                row,
                count: r.len(),
            });
        }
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
    if states.len() < 10 {
        return Err(FlightError::TooShort(states.len()));
    }
    Ok(RecordedFlight { states, dropped })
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
        assert_eq!((f.states.len(), f.dropped), (12, 2));
        assert_eq!(f.states[1].p, [1.0, 2.96, 0.3]);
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
