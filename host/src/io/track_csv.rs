//! The track CSV (`shared/spec/cli-and-files.md`, "track --out"): one pose a row,
//! `time,x,y,z,qw,qx,qy,qz,stations,sensors,rms` — frame B's origin in W (or C) in metres, the
//! unit quaternion of R_WB, the slots used (`0`, `1`, `0+1`), the number of sensor angles used
//! and their residual RMS in radians. `track` writes it row by row (a live run flushes each
//! pose as it comes); the simulator's true trajectory and libsurvive's imported poses use the
//! same columns, with the last three empty where the source does not say.

use std::fmt::Write as _;

/// The header line, as written.
pub const HEADER: &str = "time,x,y,z,qw,qx,qy,qz,stations,sensors,rms";

/// One pose.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackRow {
    pub time: f64,
    pub position: [f64; 3],
    /// `[w, x, y, z]`, unit.
    pub quaternion: [f64; 4],
    /// Slots used, `0`, `1` or `0+1`; empty when not known.
    pub stations: String,
    pub sensors: Option<usize>,
    pub rms: Option<f64>,
}

/// Why a track CSV could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackCsvError {
    #[error("{file}:1: the header is `{found}`; a track CSV starts with `{HEADER}`")]
    Header { file: String, found: String },
    #[error("{file}:{line}: {why}")]
    Row { file: String, line: usize, why: String },
}

/// One row of text, newline included.
/// Whether an output path means standard output (`--out -`).
pub fn is_stdout(path: &std::path::Path) -> bool {
    path.as_os_str() == "-"
}

pub fn row(r: &TrackRow) -> String {
    let mut s = String::with_capacity(160);
    let [x, y, z] = r.position;
    let [w, qx, qy, qz] = r.quaternion;
    let _ = write!(s, "{},{x},{y},{z},{w},{qx},{qy},{qz},{},", r.time, r.stations);
    if let Some(n) = r.sensors {
        let _ = write!(s, "{n}");
    }
    s.push(',');
    if let Some(e) = r.rms {
        let _ = write!(s, "{e}");
    }
    s.push('\n');
    s
}

/// The text of a whole track CSV.
pub fn to_csv<'a>(rows: impl IntoIterator<Item = &'a TrackRow>) -> String {
    let mut s = String::from(HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&row(r));
    }
    s
}

/// Parses a track CSV; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Vec<TrackRow>, TrackCsvError> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, h)) if h.trim() == HEADER => {}
        other => {
            return Err(TrackCsvError::Header {
                file: file.into(),
                found: other.map_or(String::new(), |(_, h)| h.trim().chars().take(80).collect()),
            })
        }
    }
    let mut out = Vec::new();
    for (i, l) in lines {
        let err = |why: String| TrackCsvError::Row {
            file: file.into(),
            line: i + 1,
            why,
        };
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != 11 {
            return Err(err(format!("{} fields; a row is {HEADER}", f.len())));
        }
        let mut v = [0.0; 8];
        for (k, x) in v.iter_mut().enumerate() {
            *x = f[k]
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(format!("`{}` is not a finite number", f[k])))?;
        }
        out.push(TrackRow {
            time: v[0],
            position: [v[1], v[2], v[3]],
            quaternion: [v[4], v[5], v[6], v[7]],
            stations: f[8].to_string(),
            sensors: (!f[9].is_empty())
                .then(|| f[9].parse().map_err(|_| err(format!("sensors `{}`", f[9]))))
                .transpose()?,
            rms: (!f[10].is_empty())
                .then(|| f[10].parse().map_err(|_| err(format!("rms `{}`", f[10]))))
                .transpose()?,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_with_and_without_the_fit_columns() {
        let rows = vec![
            TrackRow {
                time: 1.5,
                position: [0.1, -0.2, 2.5],
                quaternion: [0.5, 0.5, -0.5, 0.5],
                stations: "0+1".into(),
                sensors: Some(14),
                rms: Some(3.2e-5),
            },
            TrackRow {
                time: 1.6,
                position: [0.1, -0.2, 2.5],
                quaternion: [1.0, 0.0, 0.0, 0.0],
                stations: String::new(),
                sensors: None,
                rms: None,
            },
        ];
        let text = to_csv(&rows);
        assert!(text.lines().nth(2).unwrap().ends_with(",,,"));
        assert_eq!(parse(&text, "t.csv").unwrap(), rows);
        let e = parse(&format!("{HEADER}\n1,2,3\n"), "t.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "t.csv:2: 3 fields; a row is time,x,y,z,qw,qx,qy,qz,stations,sensors,rms"
        );
        assert!(parse("x\n", "t.csv").is_err());
    }
}
