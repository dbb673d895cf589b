//! Judging the facts: each fault one line, with the likely cause and what to do.
//!
//! The rules follow what the wire can show. A PULSE frame leaves only when its light ends, so
//! an input held lit sends nothing, exactly like one held dark or one with nothing connected:
//! the report cannot tell those apart when they last from power-on, and says so. An input that
//! stops sending while the others go on can be told apart from a dead one: it worked, then got
//! stuck (lit or dark). An input lit between the flashes (inverted polarity) sends pulses of
//! milliseconds, which no LH1 light makes.

use super::facts::{ChannelFacts, Facts};
use super::link::Link;
use serde::Serialize;

/// A stuck channel is one silent for this long at the end while others still see flashes.
pub const STUCK_AFTER_S: f64 = 1.0;
/// More bad frames than this share of all frames (beyond the first, cut one) is garbage.
pub const BAD_SHARE: f64 = 1e-3;

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Fault {
    /// A short name for scripts: `dead-channel`, `inverted`, `garbage`, …
    pub kind: &'static str,
    pub what: String,
    pub cause: String,
    pub fix: String,
}

impl Fault {
    fn new(kind: &'static str, what: String, cause: &str, fix: &str) -> Fault {
        Fault {
            kind,
            what,
            cause: cause.to_string(),
            fix: fix.to_string(),
        }
    }

    /// `fault: <what> — likely <cause>; fix: <what to do>`.
    pub fn line(&self) -> String {
        format!("fault: {} — likely {}; fix: {}", self.what, self.cause, self.fix)
    }
}

/// `channel 3` or `channels 1, 4, 5`.
fn channels(cs: &[&ChannelFacts]) -> String {
    let list: Vec<String> = cs.iter().map(|c| c.channel.to_string()).collect();
    match list.len() {
        1 => format!("channel {}", list[0]),
        _ => format!("channels {}", list.join(", ")),
    }
}

/// Every fault the facts show, most basic first (a link fault explains the rest).
pub fn judge(f: &Facts, link: &Link) -> Vec<Fault> {
    let mut out = Vec::new();
    out.extend(link.faults());
    if f.good_frames == 0 {
        if f.bytes > 0 && !link.searched() {
            out.push(Fault::new(
                "no-frames",
                format!("no intact frame in {} bytes", f.bytes),
                "not a recording of the capture board, or one made at another baud rate than the board's",
                "record again with the board's --baud (run `lighthouse check --port PORT` to find it)",
            ));
        }
        return out;
    }
    link_health(f, &mut out);
    light(f, &mut out);
    out
}

fn link_health(f: &Facts, out: &mut Vec<Fault>) {
    match f.version {
        None => out.push(Fault::new(
            "no-status",
            format!("no STATUS frames in {} intact frames", f.good_frames),
            "a board that sends no STATUS (another gateware, or a link that loses them); without them \
             the clock, the channel count and lost pulses are unknown",
            "build and load the capture gateware of this toolkit (`lighthouse gateware`), which sends one every 2^23 ticks",
        )),
        Some(v) if v != lighthouse_wire::VERSION => out.push(Fault::new(
            "version",
            format!(
                "the board speaks wire format version {v}, this host version {}",
                lighthouse_wire::VERSION
            ),
            "gateware and host from different releases",
            "rebuild the gateware with this host's `lighthouse gateware`, or update the host",
        )),
        Some(_) => {}
    }
    if let (Some(a), Some(b)) = (f.dropped_first, f.dropped_last) {
        if b > a {
            out.push(Fault::new(
                "dropped",
                format!(
                    "the gateware dropped {} pulses during the check (queue full)",
                    b - a
                ),
                "more sensors × base stations than the baud rate carries (wire format, \"Bandwidth\")",
                "build the gateware for a higher --baud, or use fewer sensors",
            ));
        }
    }
    let frames = f.good_frames + f.bad_frames;
    let bad = f.bad_beyond_first();
    if bad >= 3 && bad as f64 > BAD_SHARE * frames as f64 {
        let b = &f.bad_by_cause;
        out.push(Fault::new(
            "garbage",
            format!(
                "{bad} bad frames of {frames} ({:.2} %: crc {}, cobs {}, length {}, unknown type {}, truncated {})",
                100.0 * bad as f64 / frames as f64,
                b.crc,
                b.cobs,
                b.length,
                b.unknown_type,
                b.truncated
            ),
            "a lossy link: noise on a long or unshielded cable, a loose ground, a USB adapter or host \
             dropping data",
            "use a short cable with a common ground, another USB port or adapter, or a lower --baud",
        ));
    }
}

fn light(f: &Facts, out: &mut Vec<Fault>) {
    let inverted: Vec<&ChannelFacts> = f
        .channels
        .iter()
        .filter(|c| c.pulses >= 4 && 2 * c.long_pulses >= c.pulses)
        .collect();
    let lit: Vec<&ChannelFacts> = f.lit_channels().collect();
    let active = f.channels.iter().filter(|c| c.pulses > 0).count();
    if !inverted.is_empty() {
        let all = inverted.len() == active;
        let (what, cause, fix) = if all {
            (
                "every active channel is lit most of the time (pulses of milliseconds: the dark between the flashes)",
                "inverted polarity: the gateware built for active-high inputs with active-low sensors (the \
                 TS3633-CM1 drives its output low in light), or the reverse",
                "rebuild with `lighthouse gateware` with --active-high only for sensors that are high in light",
            )
        } else {
            (
                "is lit most of the time (pulses of milliseconds: the dark between the flashes)",
                "a sensor of the other polarity than the others (not a TS3633-CM1?), or an inverter in its wiring",
                "use the same sensor module on every input, or rewire that one",
            )
        };
        let what = if all {
            format!("{what}: {}", channels(&inverted))
        } else {
            format!("{} {what}", channels(&inverted))
        };
        out.push(Fault::new("inverted", what, cause, fix));
        if all {
            // No flash can be read through inverted inputs: "no base station" would mislead.
            return;
        }
    }
    if lit.is_empty() {
        let what = if active == 0 {
            "no pulses on any channel".to_string()
        } else {
            format!("pulses on {active} channels but no sync flash on any")
        };
        out.push(Fault::new(
            "no-station",
            what,
            "no base station on and in view (or the sensors unpowered)",
            "switch a base station on (its green light steady) and face the sensors to it within a few metres; \
             check the sensors' supply",
        ));
        return;
    }
    let dead: Vec<&ChannelFacts> = f.channels.iter().filter(|c| c.pulses == 0).collect();
    if !dead.is_empty() {
        out.push(Fault::new(
            "dead",
            format!(
                "{} saw no pulse at all while {} saw flashes",
                channels(&dead),
                channels(&lit)
            ),
            "no sensor on that input, a sensor unpowered or unplugged, or its input stuck lit or dark since \
             power-on (the wire cannot tell these apart: a pulse is sent only when its light ends)",
            "check the sensor's plug, supply and signal wire to that header pin; an unused input can be left so",
        ));
    }
    let end = lit.iter().filter_map(|c| c.last).fold(0.0, f64::max);
    let stuck: Vec<&ChannelFacts> = f
        .channels
        .iter()
        .filter(|c| c.pulses > 0 && !inverted.contains(c))
        .filter(|c| c.last.is_some_and(|t| end - t >= STUCK_AFTER_S))
        .collect();
    for c in stuck {
        out.push(Fault::new(
            "stuck",
            format!(
                "channel {} stopped at {:.2} s while others saw flashes until {end:.2} s",
                c.channel,
                c.last.unwrap_or(0.0)
            ),
            "its input stuck lit or dark (a loose contact, a sensor saturated by sunlight or a lamp), or the \
             sensor turned away from the base stations",
            "check that sensor's wiring and shade it from strong light; keep the object still and facing a station",
        ));
    }
    if f.mode == lighthouse_decode::Mode::TwoStations && f.stray_flashes * 10 > f.flashes.max(10) {
        out.push(Fault::new(
            "stations",
            format!(
                "{} of {} flashes fit neither base station's timing",
                f.stray_flashes, f.flashes
            ),
            "two base stations in the same mode, or a third one in view",
            "set one station to mode A and the other to B (or b and c with the sync cable), and switch any other off",
        ));
    }
    let ids: Vec<u32> = f.stations.iter().filter_map(|s| s.id).collect();
    if ids.len() == 2 && ids[0] == ids[1] {
        out.push(Fault::new(
            "stations",
            format!("both base-station slots report the same id 0x{:08X}", ids[0]),
            "one station's flashes decoded in both slots (its light reflected, or a decoding fault)",
            "remove reflective surfaces near the stations and check again; send the recording in if it persists",
        ));
    }
}
