//! Why a simulation could not be made: one error type for every stage, so the command line
//! says what was wrong in one line whatever failed.

use std::path::Path;

/// Why a simulation could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("bad scene: {0}")]
    Scene(String),
    #[error("bad options: {0}")]
    Options(String),
    #[error("gateware: {0}")]
    Gateware(String),
    #[error("cannot write output: {0}")]
    Output(String),
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
}

impl SimError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> SimError {
        SimError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
