//! The flags that say how swivel recordings become samples, shared by `calibrate` and
//! `validate` so that both read a run the same way (a validation of a calibration must pair,
//! correct and choose the station as the calibration did).

use crate::io::swivel_args::{self, SwivelArgError, SwivelRecording};
use lighthouse_decode::{Pairing, SampleOptions};

#[derive(Debug, clap::Args)]
pub struct SampleArgs {
    /// Pair θ and φ as measured (8.33 ms apart) instead of interpolating θ to the φ time.
    #[arg(long)]
    pub as_measured: bool,
    /// Do not apply the base station's factory calibration (from its OOTX block) to the angles.
    #[arg(long)]
    pub no_fcal: bool,
    /// Base-station slot whose sweeps are used (default: the busiest of each run).
    #[arg(long, value_name = "SLOT")]
    pub station: Option<u8>,
}

impl SampleArgs {
    /// The sample options; a `--station` every recording must have seen.
    pub fn options(&self, recs: &[SwivelRecording]) -> Result<SampleOptions, SwivelArgError> {
        Ok(SampleOptions {
            pairing: if self.as_measured {
                Pairing::AsMeasured
            } else {
                Pairing::InterpolateTheta
            },
            fcal: !self.no_fcal,
            slot: self
                .station
                .map(|s| swivel_args::check_station(recs, s))
                .transpose()?,
        })
    }
}
