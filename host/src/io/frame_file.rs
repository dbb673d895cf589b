//! Reading and writing frame files (`shared/spec/cli-and-files.md`, "Frame file"), through
//! [`super::toml_file`]: errors name the file, line and key path. The schema is
//! `lighthouse_geometry::rig::FrameSpec`; the swivel commands need three legs
//! (`FrameSpec::validate`), a tracked object none (`FrameSpec::validate_object`).

use super::toml_file::{self, TomlFileError};
use lighthouse_geometry::rig::{FrameSpec, RigError};
use std::path::Path;

/// Why a frame file could not be used.
pub type FrameFileError = TomlFileError<RigError>;

const KIND: &str = "frame file";

/// Reads, parses and checks a frame file for the swivel commands (at least three legs).
pub fn read(path: &Path) -> Result<FrameSpec, FrameFileError> {
    toml_file::read(path, KIND, FrameSpec::validate)
}

/// Reads, parses and checks the frame file of a tracked object (legs not needed).
pub fn read_object(path: &Path) -> Result<FrameSpec, FrameFileError> {
    toml_file::read(path, KIND, FrameSpec::validate_object)
}

/// Parses and checks frame-file text for the swivel commands; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<FrameSpec, FrameFileError> {
    toml_file::parse(text, file, KIND, FrameSpec::validate)
}

/// [`parse`] for a tracked object (legs not needed).
pub fn parse_object(text: &str, file: &str) -> Result<FrameSpec, FrameFileError> {
    toml_file::parse(text, file, KIND, FrameSpec::validate_object)
}

/// The text of a frame file for `frame` (a header comment, then the schema).
pub fn to_toml(frame: &FrameSpec, header: &str) -> anyhow::Result<String> {
    toml_file::to_toml(frame, header)
}

/// Writes `frame` atomically, with `header` as a comment at the top.
pub fn write(path: &Path, frame: &FrameSpec, header: &str) -> anyhow::Result<()> {
    crate::io::atomic::write_str(path, &to_toml(frame, header)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lighthouse_geometry::frames::Point;

    const GOOD: &str = r#"# test frame
name = "t"

[[sensor]]
channel = 0
position = [0.04, 0.04, 0.035]

[[sensor]]
channel = 1
name = "s2"
position = [0.04, 0.27, 0.035]

[[sensor]]
channel = 2
position = [0.27, 0.27, 0.035]

[[leg]]
name = "l1"
position = [0.0, 0.0, 0.0]

[[leg]]
name = "l2"
position = [0.0, 0.314, 0.0]

[[leg]]
name = "l3"
position = [0.314, 0.314, 0.0]

[[distance]]
between = ["l1", "l2"]
length = 0.314
"#;

    #[test]
    fn reads_a_good_frame() {
        let f = parse(GOOD, "good.toml").unwrap();
        assert_eq!(f.sensors.len(), 3);
        assert_eq!(f.sensors[1].name.as_deref(), Some("s2"));
        assert_eq!(f.legs[2].position, Point::new(0.314, 0.314, 0.0));
        assert_eq!(f.distances[0].length, 0.314);
    }

    #[test]
    fn unknown_key_names_path_and_line() {
        let bad = GOOD.replace("name = \"s2\"", "nmae = \"s2\"");
        let e = parse(&bad, "bad.toml").unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, FrameFileError::Schema { line: 10, .. }), "{msg}");
        assert!(msg.contains("sensor[1].nmae"), "{msg}");
        assert!(msg.contains("bad.toml:10"), "{msg}");

        let bad = format!("colour = 3\n{GOOD}");
        let msg = parse(&bad, "x").unwrap_err().to_string();
        assert!(msg.contains("x:1: key `colour`"), "{msg}");
    }

    #[test]
    fn wrong_type_and_missing_key_name_path_and_line() {
        let bad = GOOD.replace("position = [0.27, 0.27, 0.035]", "position = [0.27, 0.27]");
        let e = parse(&bad, "f").unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, FrameFileError::Schema { line: 15, .. }), "{msg}");
        assert!(msg.contains("sensor[2].position"), "{msg}");

        let bad = GOOD.replace("length = 0.314", "length = \"long\"");
        let msg = parse(&bad, "f").unwrap_err().to_string();
        assert!(msg.contains("distance[0].length"), "{msg}");
        assert!(msg.contains("f:31"), "{msg}");

        let bad = GOOD.replace("channel = 2\n", "");
        let msg = parse(&bad, "f").unwrap_err().to_string();
        assert!(msg.contains("channel"), "{msg}");
        assert!(msg.contains("sensor[2]"), "{msg}");
    }

    #[test]
    fn syntax_and_rule_errors() {
        let msg = parse("name = = 3", "f").unwrap_err().to_string();
        assert!(msg.starts_with("f:1:"), "{msg}");
        let bad = GOOD.replace("channel = 2", "channel = 1");
        let e = parse(&bad, "f").unwrap_err();
        assert!(
            matches!(
                e,
                FrameFileError::Invalid {
                    rule: RigError::DuplicateChannel(1),
                    ..
                }
            ),
            "{e}"
        );
        // The rule is said once, also through anyhow's `{:#}` chain.
        let chain = format!("{:#}", anyhow::Error::from(e));
        assert_eq!(chain.matches("appears more than once").count(), 1, "{chain}");
        let e = read(Path::new("/nonexistent/frame.toml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/frame.toml"), "{e}");
    }

    #[test]
    fn calibrated_frame_round_trips_and_keeps_design() {
        let f = parse(GOOD, "good.toml").unwrap();
        let m = f.with_measured(
            &[Some(Point::new(0.041, 0.039, 0.035)), None, None],
            &[None, Some(Point::new(0.001, 0.3141, 0.0)), None],
        );
        assert_eq!(m.sensors[0].design, Some(Point::new(0.04, 0.04, 0.035)));
        assert_eq!(m.sensors[0].position, Point::new(0.041, 0.039, 0.035));
        assert_eq!(m.sensors[1].design, None);
        assert_eq!(m.legs[1].design, Some(Point::new(0.0, 0.314, 0.0)));
        let text = to_toml(&m, "calibrated\nby test").unwrap();
        assert!(text.starts_with("# calibrated\n# by test\n"));
        let back = parse(&text, "out.toml").unwrap();
        assert_eq!(back, m);
        // Calibrating a calibrated frame keeps the original design.
        let again = back.with_measured(&[Some(Point::new(0.05, 0.05, 0.035)), None, None], &[]);
        assert_eq!(again.sensors[0].design, Some(Point::new(0.04, 0.04, 0.035)));
    }
}
