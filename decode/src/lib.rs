//! LH1 decoding: the capture board's bytes → pulses → sync flashes → sweep windows → sweep hits
//! → per-station samples, and each base station's OOTX info block.
//!
//! Each stage is a function of the previous one's output, so each can be tested alone; read the
//! modules in this order:
//!
//! * [`pulses`]: wire events with 64-bit ticks, the time origin and the link's health (sorted,
//!   where a stage needs time order, by `order`: the streams come nearly in order);
//! * [`flashes`]: sync pulses of all sensors grouped by overlap into flashes, each with the code
//!   of its longest pulse and the time of its earliest rise;
//! * [`slots`]: one base station or two, and which one each flash came from;
//! * [`windows`]: the sweep windows — which station swept, about which axis, from when (lost
//!   flashes inferred from the station's own previous flash) and over what period ([`period`]:
//!   the slope of a line through the station's own flash times);
//! * [`hits`]: sweep pulses turned into angles from their centre;
//! * [`samples`]: θ and φ of each sensor paired into samples;
//! * [`stations`]: OOTX frames of each base station into its info block;
//! * [`station_samples`]: one station's samples with its factory calibration undone — what the
//!   calibration, validation and tracking pipelines start from;
//! * [`self_test`]: whether a recording is the gateware's self-test pattern, as generated;
//! * [`live`]: the same stages, causally, for a live link (each window's hits as soon as it is
//!   over).
//!
//! Depends on `lighthouse-wire` (the byte format) and `lighthouse-lh1` (the signal's facts)
//! only; files, ports and reports are the host's.

pub mod flashes;
pub mod hits;
pub mod live;
mod order;
pub mod period;
pub mod pulses;
pub mod samples;
pub mod self_test;
pub mod slots;
pub mod station_samples;
pub mod stations;
pub mod windows;

pub use flashes::Flash;
pub use hits::Hit;
pub use live::{LiveDecoder, LiveEvent};
pub use pulses::Pulses;
pub use samples::{samples, Pairing, Sample, SensorSample};
pub use slots::Mode;
pub use station_samples::{busiest_slot, correct_fcal, FcalApplied, SampleOptions, StationSamples};
pub use stations::BaseStation;
pub use windows::{SyncSource, Window};

use lighthouse_lh1::BaseStationInfo;
use lighthouse_wire::{DecodeStats, Pulse};

/// Everything decoded from one recording.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// Frame-level counts: bytes, good frames, bad frames by cause.
    pub stats: DecodeStats,
    /// Tick rate (from STATUS frames; 50 MHz when the recording has none).
    pub clock_hz: f64,
    /// Pulses lost in the gateware's queue (the latest STATUS `dropped`).
    pub dropped: u32,
    /// The first STATUS's `dropped` (the counter runs from the gateware's reset).
    pub dropped_at_start: u32,
    /// Bad frames cut by the recording's start or end (see [`Pulses::cut_frames`]).
    pub cut_frames: u64,
    /// Sensor inputs the gateware reports (STATUS frames), if any came.
    pub sensors: Option<u8>,
    /// Pulses in stream order, with 64-bit rise ticks.
    pub pulses: Vec<Pulse>,
    /// Tick of the first intact frame: time zero of every `time` in this struct.
    pub origin: u64,
    /// Sync flashes in time order (those that fit no base station dropped).
    pub flashes: Vec<Flash>,
    /// One base station or two.
    pub mode: Mode,
    /// Median time from slot 0's flash to slot 1's in a window, seconds (0 with one station).
    pub slot_offset: f64,
    /// Flashes dropped because they fit neither slot.
    pub stray_flashes: usize,
    /// Sweep hits in time order.
    pub hits: Vec<Hit>,
    /// Pulses that were neither sync pulses nor usable hits, by reason.
    pub rejected: hits::Rejected,
    /// Sweep windows in time order.
    pub windows: Vec<Window>,
    /// Measured window period, seconds (median over the recording's windows).
    pub window_period: f64,
    /// Per slot: the median of its measured window periods, seconds.
    pub station_periods: [Option<f64>; 2],
    /// Base stations seen, by slot (0: the first flash of a window; 1: the second one).
    pub base_stations: Vec<BaseStation>,
    /// Seconds from the first to the last frame stamp.
    pub duration: f64,
}

impl Decoded {
    /// The info block of the first base station that sent a complete OOTX frame.
    pub fn info(&self) -> Option<&BaseStationInfo> {
        self.base_stations.iter().find_map(|s| s.info.as_ref())
    }

    /// Pulses per channel, for channels 0..=max seen.
    pub fn pulses_per_channel(&self) -> Vec<u64> {
        let n = self
            .pulses
            .iter()
            .map(|p| p.channel as usize + 1)
            .max()
            .unwrap_or(0);
        let mut v = vec![0u64; n];
        for p in &self.pulses {
            v[p.channel as usize] += 1;
        }
        v
    }
}

/// Decodes a whole recording held in memory.
pub fn decode_recording(bytes: &[u8]) -> Decoded {
    decode_pulses(pulses::collect(bytes))
}

/// Runs the LH1 stages on already collected pulses.
pub fn decode_pulses(p: Pulses) -> Decoded {
    let mut flashes = flashes::group(&p);
    let layout = slots::assign(&mut flashes, p.clock_hz);
    let built = windows::build(&flashes, &layout, p.clock_hz, |t| p.seconds(t));
    let (hits, rejected) = hits::classify(&p, &flashes, &built.windows);
    let base_stations = stations::decode(&flashes, &built.numbers);
    let duration = match (p.first_stamp, p.last_stamp) {
        (Some(a), Some(b)) => b.saturating_sub(a) as f64 / p.clock_hz,
        _ => 0.0,
    };
    Decoded {
        stats: p.stats,
        clock_hz: p.clock_hz,
        dropped: p.dropped,
        dropped_at_start: p.dropped_at_start,
        cut_frames: p.cut_frames,
        sensors: p.sensors,
        origin: p.origin(),
        flashes,
        mode: layout.mode,
        slot_offset: layout.offset / p.clock_hz,
        stray_flashes: layout.stray,
        hits,
        rejected,
        window_period: windows::overall(&built.windows),
        station_periods: built.periods,
        windows: built.windows,
        base_stations,
        duration,
        pulses: p.pulses,
    }
}
