//! Typed TOML input whose errors say where, on one line:
//! ``line 12: key `frame.sensor[2].position`: invalid type: string "a", expected an array of length 3``.
//!
//! Every TOML file of the toolkit (frame files, scene files, kappa configs) is typed by hand, so
//! a mistake must be reported where the user made it. serde's message alone names neither the
//! line nor the key, and `toml`'s own display spreads over several lines with a source excerpt.
//! This crate is the one place that joins the three pieces: the line (and, for a syntax error,
//! the column) from the span `toml` attaches to its error, the key path from
//! `serde_path_to_error`, and serde's message. The schema itself, including which keys are
//! allowed, is the target type's business: `#[serde(deny_unknown_fields)]` turns a misspelt key
//! into an error naming the key, its line and the keys accepted.
//!
//! ```
//! #[derive(Debug, serde::Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct Config {
//!     steps: usize,
//! }
//! let e = lighthouse_toml::from_str::<Config>("stpes = 3\n").unwrap_err();
//! assert_eq!(e.to_string(), "line 1: key `stpes`: unknown field `stpes`, expected `steps`");
//! ```

use serde::de::DeserializeOwned;
use std::ops::Range;

/// Where and why TOML text is not a `T`. Its display is one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// Not TOML at all (a truncated file, an unclosed `[` or `"`).
    #[error("line {line}, column {column}: not valid TOML: {message}")]
    Syntax {
        /// 1-based line.
        line: usize,
        /// 1-based column, in characters.
        column: usize,
        message: String,
    },
    /// TOML, but not the schema: a wrong type, an unknown key, a missing key.
    #[error("line {line}: {}{message}", key_prefix(.path))]
    Schema {
        /// 1-based line of the offending key or value (line 1 when the document as a whole is
        /// wrong, an empty one for instance).
        line: usize,
        /// Key path (`frame.sensor[2].position`, `sensors[1][2]`); empty for the document.
        path: String,
        message: String,
    },
}

impl Error {
    /// 1-based line of the error.
    pub fn line(&self) -> usize {
        match self {
            Error::Syntax { line, .. } | Error::Schema { line, .. } => *line,
        }
    }

    /// What is wrong, without the place.
    pub fn message(&self) -> &str {
        match self {
            Error::Syntax { message, .. } | Error::Schema { message, .. } => message,
        }
    }
}

fn key_prefix(path: &str) -> String {
    if path.is_empty() {
        String::new()
    } else {
        format!("key `{path}`: ")
    }
}

/// Deserializes `text` as a `T`, or says where the first error is.
pub fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, Error> {
    let de = toml::Deserializer::parse(text).map_err(|e| {
        let (line, column) = position(text, e.span());
        Error::Syntax {
            line,
            column,
            message: one_line(e.message()),
        }
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        Error::Schema {
            line: position(text, inner.span()).0,
            path: if path == "." { String::new() } else { path },
            message: one_line(inner.message()),
        }
    })
}

/// 1-based line and column (in characters) of the start of `span`; line 1, column 1 without one.
fn position(text: &str, span: Option<Range<usize>>) -> (usize, usize) {
    let mut offset = span.map_or(0, |s| s.start).min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |p| p + 1);
    (line, before[line_start..].chars().count() + 1)
}

/// `message` on one line: its lines trimmed and joined with `; `.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Doc {
        a: f64,
        #[serde(default)]
        t: Vec<Item>,
        #[serde(default)]
        s: Option<Section>,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Item {
        v: [f64; 2],
        #[serde(default)]
        name: Option<String>,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Section {
        n: u32,
    }

    fn err(text: &str) -> Error {
        from_str::<Doc>(text).unwrap_err()
    }

    #[test]
    fn a_good_document_parses() {
        let d: Doc = from_str("a = 1\n[[t]]\nv = [1, 2]\nname = \"x\"\n[s]\nn = 3\n").unwrap();
        assert_eq!(d.a, 1.0);
        assert_eq!(d.t[0].v, [1.0, 2.0]);
        assert_eq!(d.t[0].name.as_deref(), Some("x"));
        assert_eq!(d.s.unwrap().n, 3);
    }

    #[test]
    fn a_wrong_type_names_its_line_and_key_path() {
        let e = err("a = 1\n[[t]]\nv = [1, 2]\n[[t]]\nv = \"x\"\n");
        assert_eq!(e.line(), 5, "{e}");
        assert!(
            matches!(&e, Error::Schema { path, .. } if path == "t[1].v"),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .starts_with("line 5: key `t[1].v`: invalid type: string \"x\""),
            "{e}"
        );
        // Inside an array, and in a dotted section.
        let e = err("a = 1\n[[t]]\nv = [1, \"b\"]\n");
        assert!(
            e.to_string().starts_with("line 3: key `t[0].v[1]`: invalid type"),
            "{e}"
        );
        let e = err("a = 1\n\n[s]\nn = -1\n");
        assert!(
            e.to_string().starts_with("line 4: key `s.n`: invalid value"),
            "{e}"
        );
    }

    #[test]
    fn an_unknown_key_names_itself_its_line_and_what_is_accepted() {
        let e = err("a = 1\n[[t]]\nv = [1, 2]\nnmae = 3\n");
        assert_eq!(
            e,
            Error::Schema {
                line: 4,
                path: "t[0].nmae".into(),
                message: "unknown field `nmae`, expected `v` or `name`".into(),
            }
        );
        let e = err("b = 2\na = 1\n");
        assert_eq!(
            e.to_string(),
            "line 1: key `b`: unknown field `b`, expected one of `a`, `t`, `s`"
        );
        let e = err("a = 1\n[s]\nn = 1\nm = 2\n");
        assert_eq!(
            e.to_string(),
            "line 4: key `s.m`: unknown field `m`, expected `n`"
        );
    }

    #[test]
    fn a_missing_key_names_the_table_it_is_missing_from() {
        let e = err("a = 1\n[[t]]\nname = \"x\"\n");
        assert!(
            matches!(&e, Error::Schema { path, .. } if path == "t[0]"),
            "{e:?}"
        );
        assert!(e.message().contains("missing field `v`"), "{e}");
    }

    #[test]
    fn a_syntax_error_names_line_and_column() {
        let e = err("a = 1\nb = = 2\n");
        assert!(
            matches!(
                e,
                Error::Syntax {
                    line: 2,
                    column: 5,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(
            e.to_string().starts_with("line 2, column 5: not valid TOML: "),
            "{e}"
        );
        // A truncated file: the error is at its end.
        let e = err("a = 1\n[[t]]\nv = [1, ");
        assert!(
            matches!(
                e,
                Error::Syntax {
                    line: 3,
                    column: 8,
                    ..
                }
            ),
            "{e:?}"
        );
        assert_eq!(e.message(), "unclosed array, expected `]`");
        // Columns count characters, not bytes (`µ` is two bytes).
        let e = err("a = 1 # Grüße\nµ = = 2\n");
        assert!(
            matches!(
                e,
                Error::Syntax {
                    line: 2,
                    column: 5,
                    ..
                }
            ),
            "{e:?}"
        );
    }

    #[test]
    fn an_empty_document_lacks_its_first_required_key_at_line_1() {
        for text in ["", "\n\n", "# only a comment\n"] {
            let e = err(text);
            assert_eq!(
                e,
                Error::Schema {
                    line: 1,
                    path: String::new(),
                    message: "missing field `a`".into(),
                },
                "{text:?}"
            );
            assert_eq!(e.to_string(), "line 1: missing field `a`");
        }
    }

    #[test]
    fn every_message_is_one_line() {
        for text in [
            "a = [",
            "a = \"open\n",
            "[[t]\n",
            "a = 1\na = 2\n",
            "a = 1\n[[t]]\nv = {}\n",
            "a = 1979-05-27T07:32:00Z\n",
            "\u{feff}a = 1\nx",
        ] {
            let e = err(text);
            assert!(!e.to_string().contains('\n'), "{text:?}: {e}");
            assert!(!e.message().is_empty(), "{text:?}");
        }
    }

    #[test]
    fn positions() {
        assert_eq!(position("", None), (1, 1));
        assert_eq!(position("ab\ncd", Some(4..5)), (2, 2));
        assert_eq!(position("ab\n", Some(99..100)), (2, 1));
        // Inside a two-byte character: the character's own column.
        assert_eq!(position("é", Some(1..2)), (1, 1));
    }
}
