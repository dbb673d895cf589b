//! Typed TOML input (kappa configs) whose errors say where: `line 4: key `x.steps`: invalid
//! type: …`, on one line.
//!
//! A config is typed by hand; serde's message alone names neither the line nor the key, and
//! `toml`'s own display spreads over several lines with a source excerpt. The key path comes
//! from `serde_path_to_error`, the line from the span `toml` attaches to the error. (Frame files
//! have their own, richer walk in `frame_file`, which also lists the accepted keys.)

use serde::de::DeserializeOwned;

/// Where and why TOML text is not a `T`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {}{message}", key_prefix(.path))]
pub struct TomlError {
    /// 1-based line of the offending key or value.
    pub line: usize,
    /// Key path (`z.steps`, `sensors[2]`); empty for the whole document or a syntax error.
    pub path: String,
    pub message: String,
}

fn key_prefix(path: &str) -> String {
    if path.is_empty() {
        String::new()
    } else {
        format!("key `{path}`: ")
    }
}

/// Deserializes `text`, naming the line and key path of the first error.
pub fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, TomlError> {
    let line_of = |span: Option<std::ops::Range<usize>>| {
        let end = span.map_or(0, |s| s.start).min(text.len());
        text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() + 1
    };
    let de = toml::Deserializer::parse(text).map_err(|e| TomlError {
        line: line_of(e.span()),
        path: String::new(),
        message: format!("not valid TOML: {}", e.message().trim()),
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        TomlError {
            line: line_of(inner.span()),
            path: if path == "." { String::new() } else { path },
            message: inner.message().trim().to_string(),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        a: f64,
        t: Vec<Item>,
    }
    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Item {
        v: [f64; 2],
    }

    #[test]
    fn errors_name_line_and_key_path() {
        let ok: Doc = from_str("a = 1\n[[t]]\nv = [1, 2]\n").unwrap();
        assert_eq!(ok.t[0].v, [1.0, 2.0]);
        let e = from_str::<Doc>("a = 1\n[[t]]\nv = [1, 2]\n[[t]]\nv = \"x\"\n").unwrap_err();
        assert_eq!((e.line, e.path.as_str()), (5, "t[1].v"), "{e}");
        assert!(
            e.to_string().starts_with("line 5: key `t[1].v`: invalid type"),
            "{e}"
        );
        let e = from_str::<Doc>("a = 1\n[[t]]\nv = [1, 2]\nw = 3\n").unwrap_err();
        assert_eq!(e.line, 4, "{e}");
        assert!(e.message.contains("unknown field `w`"), "{e}");
        let e = from_str::<Doc>("a = = 1\n").unwrap_err();
        assert!(e.to_string().starts_with("line 1: not valid TOML"), "{e}");
        let e = from_str::<Doc>("").unwrap_err();
        assert!(e.message.contains("missing field `a`"), "{e}");
        assert!(!e.to_string().contains('\n'));
    }
}
