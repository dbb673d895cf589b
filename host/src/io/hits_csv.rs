//! The hits CSV (`shared/spec/cli-and-files.md`, "decode --csv"): one sweep angle a row,
//! `time,channel,axis,angle,width,station`. `lighthouse decode --csv` writes it and
//! `lighthouse track --hits` reads it, so angles from any source (another decoder, a data set)
//! can be tracked.
//!
//! Reading is strict: a row that is not six fields, a number that is not finite, an axis other
//! than 0 or 1, an angle outside ±π/2 (no sweep reaches that) or a time that runs backwards by
//! more than a window is an error naming the line, because a tracker fed one silently wrong row
//! reports a wrong pose rather than failing.

use lighthouse_lh1::{Axis, Slot, WINDOW_S};
use std::fmt::Write as _;

/// The header line, as written.
pub const HEADER: &str = "time,channel,axis,angle,width,station";

/// One sweep angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HitRow {
    /// Seconds in the input's time base.
    pub time: f64,
    pub channel: u8,
    pub axis: Axis,
    /// Radians.
    pub angle: f64,
    /// Seconds (0 when the source does not say).
    pub width: f64,
    pub station: Slot,
}

/// Why a hits CSV could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HitsCsvError {
    #[error("{file}: empty: a hits CSV starts with the header `{HEADER}`")]
    Empty { file: String },
    #[error("{file}:1: the header is `{found}`; a hits CSV starts with `{HEADER}`")]
    Header { file: String, found: String },
    #[error("{file}:{line}: {why}")]
    Row { file: String, line: usize, why: String },
}

/// Parses the text of a hits CSV; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Vec<HitRow>, HitsCsvError> {
    let mut lines = text.lines().enumerate();
    let Some((_, header)) = lines.by_ref().find(|(_, l)| !l.trim().is_empty()) else {
        return Err(HitsCsvError::Empty { file: file.into() });
    };
    if header.trim() != HEADER {
        return Err(HitsCsvError::Header {
            file: file.into(),
            found: header.trim().chars().take(80).collect(),
        });
    }
    let mut rows = Vec::new();
    let mut latest = f64::NEG_INFINITY;
    for (i, l) in lines {
        if l.trim().is_empty() {
            continue;
        }
        let err = |why: String| HitsCsvError::Row {
            file: file.into(),
            line: i + 1,
            why,
        };
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != 6 {
            return Err(err(format!("{} fields; a row is {HEADER}", f.len())));
        }
        let num = |k: usize, name: &str| -> Result<f64, HitsCsvError> {
            match f[k].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(err(format!("{name} `{}` is not a finite number", f[k]))),
            }
        };
        let time = num(0, "time")?;
        let channel: u8 = f[1]
            .parse()
            .map_err(|_| err(format!("channel `{}` is not 0–255", f[1])))?;
        let axis: Axis = f[2].parse().map_err(err)?;
        let angle = num(3, "angle")?;
        if angle.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(err(format!(
                "angle {angle} rad is outside ±π/2: no sweep reaches it"
            )));
        }
        let width = num(4, "width")?;
        if width < 0.0 {
            return Err(err(format!("width {width} s is negative")));
        }
        let station: Slot = f[5].parse().map_err(|e: String| err(format!("station: {e}")))?;
        if time < latest - WINDOW_S {
            return Err(err(format!(
                "time {time} s is before the earlier row's {latest} s: rows go in time order"
            )));
        }
        latest = latest.max(time);
        rows.push(HitRow {
            time,
            channel,
            axis,
            angle,
            width,
            station,
        });
    }
    Ok(rows)
}

/// The text of a hits CSV.
pub fn to_csv(rows: impl IntoIterator<Item = HitRow>) -> String {
    let mut s = String::from(HEADER);
    s.push('\n');
    for h in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            h.time, h.channel, h.axis, h.angle, h.width, h.station
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors_name_the_line() {
        let rows = vec![
            HitRow {
                time: 0.001,
                channel: 3,
                axis: Axis::Phi,
                angle: -0.25,
                width: 5e-6,
                station: Slot::Second,
            },
            HitRow {
                time: 0.002,
                channel: 4,
                axis: Axis::Theta,
                angle: 0.5,
                width: 0.0,
                station: Slot::First,
            },
        ];
        let text = to_csv(rows.clone());
        assert_eq!(parse(&text, "h.csv").unwrap(), rows);
        let bad = |body: &str| {
            parse(&format!("{HEADER}\n{body}\n"), "h.csv")
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            bad("0.1,1,0,NaN,0,0"),
            "h.csv:2: angle `NaN` is not a finite number"
        );
        assert!(bad("0.1,1,0,1.6,0,0").contains("outside ±π/2"));
        assert!(bad("0.1,1,2,0.1,0,0").starts_with("h.csv:2: axis 2"));
        assert!(bad("0.1,1,0,0.1,0,3").starts_with("h.csv:2: station: slot 3"));
        assert!(bad("0.1,1,0,0.1").contains("4 fields"));
        assert!(bad("0.5,1,0,0.1,0,0\n0.1,1,0,0.1,0,0").starts_with("h.csv:3: time 0.1 s is before"));
        assert!(parse("", "h.csv").unwrap_err().to_string().contains("empty"));
        assert!(parse("a,b\n", "h.csv")
            .unwrap_err()
            .to_string()
            .contains("the header is `a,b`"));
    }
}
