//! Wire events → pulses with 64-bit ticks, plus what the STATUS frames say.

use lighthouse_wire::{DecodeStats, Event, EventDecoder, Pulse, Status, DE0_NANO_CLOCK_HZ};

/// The pulses of a recording and what the link said about itself.
#[derive(Debug, Clone, Default)]
pub struct Pulses {
    pub pulses: Vec<Pulse>,
    pub stats: DecodeStats,
    /// Tick rate from the first STATUS frame, or the DE0-Nano's when there is none.
    pub clock_hz: f64,
    /// Latest STATUS `dropped` counter.
    pub dropped: u32,
    /// The first STATUS's `dropped` counter (the count runs from the gateware's reset, so
    /// `dropped − dropped_at_start` is what was lost while recording).
    pub dropped_at_start: u32,
    /// Bad frames that the recording's start or end cut (the bytes before the first delimiter,
    /// a partial frame at the end), not the link's fault; counted in `stats` too.
    pub cut_frames: u64,
    /// Number of sensor inputs the gateware reports.
    pub sensors: Option<u8>,
    /// Stamp of the first intact frame (time zero).
    pub first_stamp: Option<u64>,
    /// Stamp of the last intact frame.
    pub last_stamp: Option<u64>,
}

impl Pulses {
    /// Time zero in ticks.
    pub fn origin(&self) -> u64 {
        self.first_stamp.unwrap_or(0)
    }

    /// Seconds from time zero to `tick` (which may precede it).
    pub fn seconds(&self, tick: f64) -> f64 {
        (tick - self.origin() as f64) / self.clock_hz
    }
}

/// Decodes the frames of a recording.
pub fn collect(bytes: &[u8]) -> Pulses {
    let mut d = EventDecoder::new();
    let mut out = Pulses {
        pulses: Vec::with_capacity(bytes.len() / 11),
        ..Default::default()
    };
    let mut clock = None;
    d.push(bytes, |e| {
        let stamp = match e {
            Event::Pulse(p) => {
                out.pulses.push(p);
                p.rise
            }
            Event::Status(Status {
                now,
                dropped,
                clock_hz,
                sensors,
                ..
            }) => {
                if clock.is_none() && clock_hz > 0 {
                    clock = Some(clock_hz as f64);
                }
                if out.sensors.is_none() {
                    out.dropped_at_start = dropped;
                }
                out.dropped = out.dropped.max(dropped);
                out.sensors = Some(sensors);
                now
            }
        };
        out.first_stamp.get_or_insert(stamp);
        out.last_stamp = Some(out.last_stamp.map_or(stamp, |l: u64| l.max(stamp)));
    });
    d.finish();
    out.stats = *d.stats();
    let cut_first = bytes
        .iter()
        .position(|&b| b == lighthouse_wire::DELIMITER)
        .is_some_and(|i| lighthouse_wire::decode_all(&bytes[..=i]).1.bad_frames() == 1);
    out.cut_frames = cut_first as u64 + out.stats.truncated;
    out.clock_hz = clock.unwrap_or(DE0_NANO_CLOCK_HZ as f64);
    out
}
