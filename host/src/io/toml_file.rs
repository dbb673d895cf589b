//! Files a user types by hand in TOML (frame files, stations files): read, parse against their
//! schema, check their rules, and say where a mistake is.
//!
//! Every error names the file, the line and the key path (`sensor[2].position`), through
//! `lighthouse_toml`. Unknown keys are errors because a misspelt optional key (`desing = …`)
//! would otherwise be silently ignored; each schema says so with
//! `#[serde(deny_unknown_fields)]`, and serde's message then lists the keys accepted. After
//! parsing, the schema's own rules (unique channels, proper rotations, …) are checked.

use serde::de::DeserializeOwned;
use std::fmt::Write as _;
use std::path::Path;

/// Why a file of `kind` ("frame file", "stations file") could not be used; `R` says why its
/// content breaks the schema's rules.
#[derive(Debug, thiserror::Error)]
pub enum TomlFileError<R: std::error::Error + 'static> {
    // The cause is part of the message (and deliberately not a `source`, which `{:#}` would
    // print a second time).
    #[error("cannot read {kind} {file}: {cause}")]
    Io {
        kind: &'static str,
        file: String,
        cause: std::io::Error,
    },
    /// Not TOML at all.
    #[error("{file}:{line}:{column}: not valid TOML: {message}")]
    Syntax {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// TOML, but not the schema (unknown key, wrong type, missing key).
    #[error("{file}:{line}: {}{message}", key_prefix(.path))]
    Schema {
        file: String,
        line: usize,
        path: String,
        message: String,
    },
    /// Nothing but whitespace and comments: usually a save that did not happen.
    #[error("{file}: the {kind} is empty")]
    Empty { kind: &'static str, file: String },
    /// The schema is right but the content makes no sense.
    #[error("{file}: {rule}")]
    Invalid { file: String, rule: R },
}

fn key_prefix(path: &str) -> String {
    if path.is_empty() {
        String::new()
    } else {
        format!("key `{path}`: ")
    }
}

/// Reads, parses and checks a file of `kind`.
pub fn read<T: DeserializeOwned, R: std::error::Error>(
    path: &Path,
    kind: &'static str,
    rules: impl FnOnce(&T) -> Result<(), R>,
) -> Result<T, TomlFileError<R>> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|cause| TomlFileError::Io {
        kind,
        file: file.clone(),
        cause,
    })?;
    parse(&text, &file, kind, rules)
}

/// Parses and checks the text of a file of `kind`; `file` names it in error messages.
pub fn parse<T: DeserializeOwned, R: std::error::Error>(
    text: &str,
    file: &str,
    kind: &'static str,
    rules: impl FnOnce(&T) -> Result<(), R>,
) -> Result<T, TomlFileError<R>> {
    let file = file.to_string();
    // Every table of these files is optional to serde, so an empty file would otherwise read
    // as one with nothing in it.
    if text
        .lines()
        .all(|l| l.trim().is_empty() || l.trim_start().starts_with('#'))
    {
        return Err(TomlFileError::Empty { kind, file });
    }
    let value: T = lighthouse_toml::from_str(text).map_err(|e| match e {
        lighthouse_toml::Error::Syntax {
            line,
            column,
            message,
        } => TomlFileError::Syntax {
            file: file.clone(),
            line,
            column,
            message,
        },
        lighthouse_toml::Error::Schema { line, path, message } => TomlFileError::Schema {
            file: file.clone(),
            line,
            path,
            message,
        },
    })?;
    rules(&value).map_err(|rule| TomlFileError::Invalid { file, rule })?;
    Ok(value)
}

/// The text of a file for `value`: `header` as comment lines, then the schema.
pub fn to_toml<T: serde::Serialize>(value: &T, header: &str) -> anyhow::Result<String> {
    let body = toml::to_string(value)?;
    let mut out = String::new();
    for line in header.lines() {
        let _ = writeln!(out, "# {line}");
    }
    out.push_str(&body);
    Ok(out)
}
