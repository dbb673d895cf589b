//! The `--swivel LEG=FILE` arguments of `calibrate` and `validate`: which recording belongs to
//! which leg of the frame.
//!
//! Everything that can be wrong with the arguments is checked before any recording is decoded,
//! so a typo in the last argument does not cost the time of decoding the first ones.

use lighthouse_geometry::rig::FrameSpec;
use lighthouse_lh1::Slot;
use std::path::PathBuf;

/// One `--swivel` argument, checked against the frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SwivelArg {
    /// Leg name as in the frame file.
    pub leg: String,
    /// Index of the leg in `FrameSpec::legs`.
    pub leg_index: usize,
    pub path: PathBuf,
}

/// One swivel recording, read and decoded.
#[derive(Debug)]
pub struct SwivelRecording {
    pub leg: String,
    pub leg_index: usize,
    pub path: PathBuf,
    pub decoded: lighthouse_decode::Decoded,
}

/// What is wrong with the `--swivel` arguments.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SwivelArgError {
    #[error("no --swivel LEG=FILE arguments given")]
    None,
    #[error("--swivel `{0}`: expected LEG=FILE")]
    Malformed(String),
    #[error("--swivel `{arg}`: the frame has no leg \"{leg}\" (its legs are: {known})")]
    UnknownLeg { arg: String, leg: String, known: String },
    #[error("--swivel: leg \"{0}\" is given more than once")]
    DuplicateLeg(String),
    #[error("--swivel: legs \"{0}\" and \"{1}\" are given the same recording {2}")]
    SameFile(String, String, String),
    #[error("--swivel {leg}={path}: no such file")]
    MissingFile { leg: String, path: String },
    #[error("--swivel {leg}={path}: cannot read: {message}")]
    Unreadable {
        leg: String,
        path: String,
        message: String,
    },
    /// The file holds no usable samples: empty, not a recording, or no base station in it.
    #[error("--swivel {leg}={path}: no usable samples: {why}")]
    Unusable { leg: String, path: String, why: String },
    /// Sensors of the frame that no recording ever saw: usually a wrong channel number.
    #[error(
        "{sensors} of the frame {verb} seen in none of the recordings (channels seen: {seen}); \
         check the channels in the frame file"
    )]
    NeverSeen {
        sensors: String,
        verb: &'static str,
        seen: String,
    },
    /// `--station SLOT` names a slot that is not a slot, or one a run never saw.
    #[error(
        "--station {station}: leg {leg} has no sweep of base-station slot {station} (slots seen: {seen})"
    )]
    StationUnseen { station: u8, leg: String, seen: String },
}

/// Parses `LEG=FILE` arguments against `frame`: every leg must exist, at most once, and every
/// file must exist. The result keeps the order of the arguments.
pub fn parse(args: &[String], frame: &FrameSpec) -> Result<Vec<SwivelArg>, SwivelArgError> {
    if args.is_empty() {
        return Err(SwivelArgError::None);
    }
    let mut out: Vec<SwivelArg> = Vec::with_capacity(args.len());
    for arg in args {
        let Some((leg, file)) = arg.split_once('=') else {
            return Err(SwivelArgError::Malformed(arg.clone()));
        };
        let leg = leg.trim();
        if leg.is_empty() || file.is_empty() {
            return Err(SwivelArgError::Malformed(arg.clone()));
        }
        let Some(leg_index) = frame.leg_index(leg) else {
            let known = frame
                .legs
                .iter()
                .map(|l| l.name.as_str())
                .collect::<Vec<_>>()
                .join(", ");
            return Err(SwivelArgError::UnknownLeg {
                arg: arg.clone(),
                leg: leg.to_string(),
                known,
            });
        };
        if out.iter().any(|a| a.leg_index == leg_index) {
            return Err(SwivelArgError::DuplicateLeg(leg.to_string()));
        }
        let path = PathBuf::from(file);
        if !path.is_file() {
            return Err(SwivelArgError::MissingFile {
                leg: leg.to_string(),
                path: file.to_string(),
            });
        }
        // Two legs cannot share a run; canonical paths catch `./a.lhs` vs `a.lhs`.
        let canon = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        if let Some(other) = out
            .iter()
            .find(|a| std::fs::canonicalize(&a.path).unwrap_or_else(|_| a.path.clone()) == canon)
        {
            return Err(SwivelArgError::SameFile(
                other.leg.clone(),
                leg.to_string(),
                file.to_string(),
            ));
        }
        out.push(SwivelArg {
            leg: leg.to_string(),
            leg_index,
            path,
        });
    }
    Ok(out)
}

/// Reads one recording's bytes.
pub fn read_bytes(arg: &SwivelArg) -> Result<Vec<u8>, SwivelArgError> {
    std::fs::read(&arg.path).map_err(|e| SwivelArgError::Unreadable {
        leg: arg.leg.clone(),
        path: arg.path.display().to_string(),
        message: e.to_string(),
    })
}

/// Reads and decodes one recording with `lighthouse::lh1`.
pub fn load_one(arg: &SwivelArg) -> Result<SwivelRecording, SwivelArgError> {
    let bytes = read_bytes(arg)?;
    let decoded = lighthouse_decode::decode_recording(&bytes);
    Ok(SwivelRecording {
        leg: arg.leg.clone(),
        leg_index: arg.leg_index,
        path: arg.path.clone(),
        decoded,
    })
}

/// Parses the arguments, then reads and decodes every recording, and checks that each holds
/// usable samples and every sensor of the frame is seen.
///
/// The recordings are decoded on as many threads as the machine has cores (a calibration's
/// four legs are four independent decodes, each a third of a command's time); results and
/// the error reported, the first in argument order, are those of decoding them in turn.
pub fn load(args: &[String], frame: &FrameSpec) -> Result<Vec<SwivelRecording>, SwivelArgError> {
    let parsed = parse(args, frame)?;
    let recs: Vec<SwivelRecording> = lighthouse_geometry::parallel::in_parallel(&parsed, load_one)
        .into_iter()
        .collect::<Result<_, _>>()?;
    check_usable(&recs)?;
    check_seen(frame, &recs)?;
    Ok(recs)
}

/// Why a decoded recording holds no usable sample: empty, not a recording, or no sweep hit.
pub fn unusable(rec: &SwivelRecording) -> Option<String> {
    let d = &rec.decoded;
    crate::io::recording::unusable(d).or_else(|| {
        d.hits.is_empty().then(|| {
            format!(
                "no sweep hit in {} intact frames ({} pulses): no base station swept the sensors",
                d.stats.frames, d.stats.pulses
            )
        })
    })
}

/// Refuses the first recording without a usable sample: a `--swivel` file that holds nothing
/// is the wrong file (or a run at the wrong baud rate), and using the others without it would
/// silently change the result.
pub fn check_usable(recs: &[SwivelRecording]) -> Result<(), SwivelArgError> {
    for r in recs {
        if let Some(why) = unusable(r) {
            return Err(SwivelArgError::Unusable {
                leg: r.leg.clone(),
                path: r.path.display().to_string(),
                why,
            });
        }
    }
    Ok(())
}

/// Refuses a frame with a sensor that no recording saw: it can be neither placed nor used for
/// a pose, and the cause is nearly always a wrong `channel` (or a sensor that is not wired).
pub fn check_seen(frame: &FrameSpec, recs: &[SwivelRecording]) -> Result<(), SwivelArgError> {
    let seen: std::collections::BTreeSet<u8> = recs
        .iter()
        .flat_map(|r| r.decoded.hits.iter().map(|h| h.channel))
        .collect();
    let missing: Vec<String> = frame
        .sensors
        .iter()
        .filter(|s| !seen.contains(&s.channel))
        .map(|s| match &s.name {
            Some(n) => format!("sensor {n} (channel {})", s.channel),
            None => format!("sensor channel {}", s.channel),
        })
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    Err(SwivelArgError::NeverSeen {
        verb: if missing.len() == 1 { "is" } else { "are" },
        sensors: missing.join(", "),
        seen: seen.iter().map(u8::to_string).collect::<Vec<_>>().join(", "),
    })
}

/// The slot `--station` asks for, checked against every run: each must hold that station's
/// sweeps (a calibration or validation from one station's view needs them all).
pub fn check_station(recs: &[SwivelRecording], station: u8) -> Result<Slot, SwivelArgError> {
    for r in recs {
        let seen: std::collections::BTreeSet<u8> = r.decoded.hits.iter().map(|h| h.slot.into()).collect();
        if !seen.contains(&station) {
            return Err(SwivelArgError::StationUnseen {
                station,
                leg: r.leg.clone(),
                seen: seen.iter().map(u8::to_string).collect::<Vec<_>>().join(", "),
            });
        }
    }
    Slot::from_index(station as usize).ok_or_else(|| SwivelArgError::StationUnseen {
        station,
        leg: recs.first().map_or_else(String::new, |r| r.leg.clone()),
        seen: String::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_geometry::rig::{LegSpec, SensorSpec};

    fn frame() -> FrameSpec {
        FrameSpec {
            name: None,
            sensors: (0..3)
                .map(|c| SensorSpec {
                    channel: c,
                    name: None,
                    position: [c as f64 * 0.1, 0.1, 0.03].into(),
                    design: None,
                    normal: None,
                })
                .collect(),
            legs: ["l1", "l2", "l3"]
                .iter()
                .enumerate()
                .map(|(i, n)| LegSpec {
                    name: n.to_string(),
                    position: [i as f64 * 0.3, 0.0, 0.0].into(),
                    design: None,
                })
                .collect(),
            distances: vec![],
        }
    }

    #[test]
    fn parses_and_refuses() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.lhs");
        let b = dir.path().join("b.lhs");
        std::fs::write(&a, b"").unwrap();
        std::fs::write(&b, b"").unwrap();
        let f = frame();
        let args = vec![format!("l3={}", a.display()), format!("l1={}", b.display())];
        let parsed = parse(&args, &f).unwrap();
        assert_eq!(parsed.len(), 2);
        assert_eq!((parsed[0].leg.as_str(), parsed[0].leg_index), ("l3", 2));
        assert_eq!(parsed[1].path, b);

        assert_eq!(parse(&[], &f), Err(SwivelArgError::None));
        assert_eq!(
            parse(&["l1".into()], &f),
            Err(SwivelArgError::Malformed("l1".into()))
        );
        assert_eq!(
            parse(&["=x".into()], &f),
            Err(SwivelArgError::Malformed("=x".into()))
        );
        let e = parse(&[format!("l9={}", a.display())], &f).unwrap_err();
        assert!(
            e.to_string().contains("no leg \"l9\" (its legs are: l1, l2, l3)"),
            "{e}"
        );
        let dup = vec![format!("l1={}", a.display()), format!("l1={}", b.display())];
        assert_eq!(parse(&dup, &f), Err(SwivelArgError::DuplicateLeg("l1".into())));
        let missing = dir.path().join("nope.lhs").display().to_string();
        let e = parse(&[format!("l2={missing}")], &f).unwrap_err();
        assert!(matches!(e, SwivelArgError::MissingFile { .. }));
        assert!(e.to_string().contains("nope.lhs: no such file"), "{e}");
        let same = vec![format!("l1={}", a.display()), format!("l2={}", a.display())];
        assert!(matches!(parse(&same, &f), Err(SwivelArgError::SameFile(..))));
        // A directory is not a recording.
        let e = parse(&[format!("l2={}", dir.path().display())], &f).unwrap_err();
        assert!(matches!(e, SwivelArgError::MissingFile { .. }));
    }
}
