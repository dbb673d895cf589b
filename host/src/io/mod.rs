//! Files, serial ports and the terminal: the only place the library touches the outside world.

pub mod atomic;
pub mod frame_file;
pub mod hits_csv;
pub mod libsurvive;
pub mod recording;
pub mod serial;
pub mod stations_file;
pub mod swivel_args;
pub mod toml_file;
pub mod track_csv;
