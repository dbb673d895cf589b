//! The samples a pipeline works on: one base station's, paired as asked, with the station's
//! factory calibration undone.
//!
//! Calibration, validation and tracking all need the same three decisions — which base station
//! (the one asked for, or the one with the most samples), how θ and φ are paired, and whose
//! factory calibration to undo — so they are made here, once. A run whose own OOTX frames were
//! all lost on the link borrows the values of the same slot from another run of its session
//! (one session, one set of base stations): correcting some runs of a session and not others
//! bends a calibrated frame (0.35 mm instead of 0.09 mm on the paper scene at 57,600 baud,
//! where three of four runs lost their OOTX frame).

use crate::{samples, Decoded, Pairing, Sample};
use lighthouse_lh1::{BaseStationInfo, Slot};

/// How a recording's hits become a pipeline's samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SampleOptions {
    pub pairing: Pairing,
    /// Undo the base station's factory calibration when its OOTX info block is known.
    pub fcal: bool,
    /// The base station to use; `None`: the one with the most samples.
    pub slot: Option<Slot>,
}

impl Default for SampleOptions {
    fn default() -> Self {
        SampleOptions {
            pairing: Pairing::InterpolateTheta,
            fcal: true,
            slot: None,
        }
    }
}

/// The factory calibration that was undone on a station's samples.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct FcalApplied {
    /// OOTX id of the base station whose values were used.
    pub id: u32,
    /// The run they came from, when this recording's own OOTX frames were all lost.
    pub from: Option<String>,
}

/// One base station's samples of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct StationSamples {
    pub slot: Slot,
    /// In time order.
    pub samples: Vec<Sample>,
    /// `None` when not applied: switched off, no OOTX frame received, or a base station without
    /// factory calibration (it sends zeros).
    pub fcal: Option<FcalApplied>,
}

impl Decoded {
    /// The info block of the base station in `slot`, once a complete OOTX frame arrived.
    pub fn station_info(&self, slot: Slot) -> Option<&BaseStationInfo> {
        self.base_stations
            .iter()
            .find(|s| s.slot == slot)
            .and_then(|s| s.info.as_ref())
    }

    /// The info block of `slot`: this recording's own, or else the first one of the same slot
    /// in `session`, with the name of the run it came from.
    pub fn session_info<'a>(
        &'a self,
        slot: Slot,
        session: &[(&'a str, &'a Decoded)],
    ) -> Option<(&'a BaseStationInfo, Option<&'a str>)> {
        match self.station_info(slot) {
            Some(i) => Some((i, None)),
            None => session
                .iter()
                .find_map(|(run, d)| d.station_info(slot).map(|i| (i, Some(*run)))),
        }
    }

    /// The samples of one base station, ready for a pipeline (see the module doc); `session`
    /// holds the other runs of the same session (may be empty, may include this one).
    pub fn station_samples(&self, opts: &SampleOptions, session: &[(&str, &Decoded)]) -> StationSamples {
        let mut all = samples(&self.hits, opts.pairing);
        let slot = opts.slot.unwrap_or_else(|| busiest_slot(&all));
        all.retain(|s| s.slot == slot);
        let mut fcal = None;
        if opts.fcal {
            if let Some((info, from)) = self.session_info(slot, session) {
                if !info.fcal.is_zero() {
                    correct_fcal(&mut all, &info.fcal);
                    fcal = Some(FcalApplied {
                        id: info.id,
                        from: from.map(str::to_string),
                    });
                }
            }
        }
        StationSamples {
            slot,
            samples: all,
            fcal,
        }
    }
}

/// The slot with the most samples (ties: the first slot).
pub fn busiest_slot(samples: &[Sample]) -> Slot {
    let mut counts = [0usize; 2];
    for s in samples {
        counts[s.slot.index()] += 1;
    }
    if counts[1] > counts[0] {
        Slot::Second
    } else {
        Slot::First
    }
}

/// Undoes the base station's factory calibration on every sensor sample (both angles at once:
/// the tilt and curve terms of one rotor depend on the other axis). See `lighthouse_lh1::fcal`.
pub fn correct_fcal(samples: &mut [Sample], fcal: &lighthouse_lh1::Fcal) {
    if fcal.is_zero() {
        return;
    }
    // Per channel, the last correction: the next sweep's is predicted from it.
    let mut last: Vec<Option<lighthouse_lh1::fcal::LastCorrection>> = vec![None; 256];
    let fcal = fcal.corrector();
    for s in samples {
        for x in &mut s.sensors {
            let slot = &mut last[x.channel as usize];
            let ([t, p], next) = fcal.correct_next([x.theta, x.phi], slot.as_ref());
            *slot = Some(next);
            x.theta = t;
            x.phi = p;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SensorSample;

    fn sample(slot: Slot, theta: f64, phi: f64) -> Sample {
        Sample {
            slot,
            window: 0,
            time: 0.0,
            sensors: vec![SensorSample {
                channel: 0,
                theta,
                phi,
                t_theta: 0.0,
                t_phi: 0.0,
                interpolated: false,
            }],
        }
    }

    #[test]
    fn busiest_slot_wins_and_ties_go_to_the_first() {
        let s = |slot| sample(slot, 0.0, 0.0);
        assert_eq!(
            busiest_slot(&[s(Slot::Second), s(Slot::First), s(Slot::Second)]),
            Slot::Second
        );
        assert_eq!(busiest_slot(&[s(Slot::Second), s(Slot::First)]), Slot::First);
        assert_eq!(busiest_slot(&[]), Slot::First);
    }

    #[test]
    fn fcal_correction_inverts_the_model() {
        let f = lighthouse_lh1::Fcal {
            phase: [0.01, -0.02],
            tilt: [0.003, 0.0],
            ..Default::default()
        };
        let [mt, mp] = f.distort([0.2, -0.1]);
        let mut s = vec![sample(Slot::First, mt, mp)];
        correct_fcal(&mut s, &f);
        assert!((s[0].sensors[0].theta - 0.2).abs() < 1e-12 && (s[0].sensors[0].phi + 0.1).abs() < 1e-12);
    }
}
