//! Reading and writing stations files (`shared/spec/cli-and-files.md`, "Stations file"), through
//! [`super::toml_file`]: errors name the file, line and key path. The schema and its rules are
//! `lighthouse_geometry::stations::StationsSpec`.

use super::toml_file::{self, TomlFileError};
use lighthouse_geometry::stations::{StationsError, StationsSpec};
use std::path::Path;

/// Why a stations file could not be used.
pub type StationsFileError = TomlFileError<StationsError>;

const KIND: &str = "stations file";

/// Reads, parses and checks a stations file.
pub fn read(path: &Path) -> Result<StationsSpec, StationsFileError> {
    toml_file::read(path, KIND, StationsSpec::validate)
}

/// Parses and checks stations-file text; `file` names it in error messages.
pub fn parse(text: &str, file: &str) -> Result<StationsSpec, StationsFileError> {
    toml_file::parse(text, file, KIND, StationsSpec::validate)
}

/// The text of a stations file (a header comment, then the schema).
pub fn to_toml(spec: &StationsSpec, header: &str) -> anyhow::Result<String> {
    toml_file::to_toml(spec, header)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"# two stations
[[station]]
slot = 0
id = 0xF77E21F3
origin = [0.0, 0.0, 0.0]
rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]

[[station]]
slot = 1
origin = [1.0, 0.0, 2.0]
rotation = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
[station.fcal]
phase = [0.0228, 0.0291]
tilt = [-0.0095, -0.0079]
curve = [0.0023, 0.0021]
gibphase = [1.81, -1.18]
gibmag = [0.0206, -0.0123]
"#;

    #[test]
    fn reads_writes_and_says_where_it_is_wrong() {
        let s = parse(GOOD, "s.toml").unwrap();
        assert_eq!(s.stations.len(), 2);
        assert_eq!(parse(&to_toml(&s, "again").unwrap(), "again.toml").unwrap(), s);
        let e = parse(&GOOD.replace("slot = 1", "slot = 2"), "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.toml:9: key `station[1].slot`"), "{e}");
        let e = parse(&GOOD.replace("gibmag", "gibmagg"), "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `gibmagg`"), "{e}");
        let e = parse(
            &GOOD.replace("[0.0, 0.0, -1.0], [0.0, 1.0", "[0.0, 0.0, -1.0], [0.5, 1.0"),
            "s.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("s.toml: station in slot 1: the rotation is not a rotation"),
            "{e}"
        );
        let e = parse("# nothing\n", "s.toml").unwrap_err().to_string();
        assert_eq!(e, "s.toml: the stations file is empty");
        let e = read(Path::new("/nonexistent/s.toml")).unwrap_err().to_string();
        assert!(
            e.starts_with("cannot read stations file /nonexistent/s.toml"),
            "{e}"
        );
    }
}
