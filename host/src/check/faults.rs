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
        if f.bytes == 0 && !link.searched() {
            out.push(Fault::new(
                "no-bytes",
                "the recording is empty".to_string(),
                "a recorder that received nothing: the board not sending, or the wrong port",
                "run `lighthouse check --port PORT` on the board itself",
            ));
        }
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
    if let Some(v) = f.self_test.as_ref().filter(|v| !v.ok()) {
        out.push(Fault::new(
            "self-test",
            v.line(),
            "the board, the gateware's input path of the channels named, or the link (bad frames, dropped pulses)",
            "see gateware/README.md, \"Bring-up\", for what each difference means",
        ));
    }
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
                if lit.len() <= 4 {
                    channels(&lit)
                } else {
                    format!("{} other channels", lit.len())
                }
            ),
            "no sensor on that input, a sensor unpowered or unplugged, or its input stuck lit or dark since \
             power-on (the wire cannot tell these apart: a pulse is sent only when its light ends)",
            "check the sensor's plug, supply and signal wire to that header pin; an unused input can be left so",
        ));
    }
    let no_flash: Vec<&ChannelFacts> = f
        .channels
        .iter()
        .filter(|c| c.pulses > 0 && c.flashes == 0 && !inverted.contains(c))
        .collect();
    if !no_flash.is_empty() {
        let pulses: Vec<String> = no_flash
            .iter()
            .map(|c| format!("{} on {}", c.pulses, c.channel))
            .collect();
        out.push(Fault::new(
            "no-flash",
            format!(
                "{} saw pulses ({}) but no sync flash while others saw flashes",
                channels(&no_flash),
                pulses.join(", ")
            ),
            "a sensor that sees no base station (facing away, covered), or noise on an input with no sensor",
            "face that sensor to a station; an unused input can be tied to its dark level",
        ));
    }
    let end = lit.iter().filter_map(|c| c.last).fold(0.0, f64::max);
    let stuck: Vec<&ChannelFacts> = lit
        .iter()
        .copied()
        .filter(|c| !inverted.contains(c))
        .filter(|c| c.last.is_some_and(|t| end - t >= STUCK_AFTER_S))
        .collect();
    if !stuck.is_empty() {
        let times: Vec<String> = stuck
            .iter()
            .map(|c| format!("{} at {:.2} s", c.channel, c.last.unwrap_or(0.0)))
            .collect();
        out.push(Fault::new(
            "stuck",
            format!(
                "{} stopped ({}) while others saw flashes until {end:.2} s",
                channels(&stuck),
                times.join(", ")
            ),
            "an input stuck lit or dark (a loose contact, a sensor saturated by sunlight or a lamp), or the \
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

#[cfg(test)]
mod tests {
    use crate::check::link::{Link, Probe};
    use crate::check::Report;
    use lighthouse_sim::pins::{PinFault, PinFaultKind};
    use lighthouse_wire::{decode_all, Frame};

    /// Three seconds of the paper scene's first leg, with `faults` on its inputs.
    fn stream(faults: Vec<PinFault>) -> Vec<u8> {
        let mut s = lighthouse_sim::Scene::paper();
        s.swivel.legs = Some(vec!["l1".into()]);
        s.faults = faults;
        let opts = lighthouse_sim::SimOptions {
            duration: Some(3.0),
            ..Default::default()
        };
        lighthouse_sim::simulate(&s, &opts)
            .unwrap()
            .recordings
            .remove(0)
            .1
    }

    fn file() -> Link {
        Link::File { path: "r.lhs".into() }
    }

    fn kinds(r: &Report) -> Vec<&'static str> {
        r.faults.iter().map(|f| f.kind).collect()
    }

    /// The stream's frames re-encoded after `edit` (None drops the frame).
    fn reencode(bytes: &[u8], mut edit: impl FnMut(Frame) -> Option<Frame>) -> Vec<u8> {
        let (frames, _) = decode_all(bytes);
        let mut out = Vec::new();
        for f in frames.into_iter().filter_map(&mut edit) {
            f.encode_into(&mut out);
        }
        out
    }

    #[test]
    fn a_clean_stream_has_no_fault_and_one_inverted_sensor_is_named_alone() {
        let clean = Report::new(file(), &stream(Vec::new()));
        assert!(clean.faults.is_empty(), "{}", clean.text());
        assert_eq!(clean.exit_code(), 0);
        let r = Report::new(
            file(),
            &stream(vec![PinFault {
                channels: vec![2],
                kind: PinFaultKind::Inverted,
                from: 0.0,
            }]),
        );
        assert_eq!(kinds(&r), ["inverted"], "{}", r.text());
        assert!(r.faults[0]
            .line()
            .starts_with("fault: channel 2 is lit most of the time"));
        assert_eq!(r.exit_code(), 1);
        let c = &r.facts.channels[2];
        assert!(c.long_pulses * 2 >= c.pulses && c.flashes == 0, "{c:?}");
    }

    #[test]
    fn missing_status_another_version_and_lost_pulses_are_named() {
        let bytes = stream(Vec::new());
        let no_status = reencode(&bytes, |f| matches!(f, Frame::Pulse(_)).then_some(f));
        let r = Report::new(file(), &no_status);
        assert_eq!(kinds(&r), ["no-status"], "{}", r.text());
        assert!(r.text().contains("board          unknown (no STATUS frame)"));

        let v2 = reencode(&bytes, |f| match f {
            Frame::Status(mut s) => {
                s.version = 2;
                Some(Frame::Status(s))
            }
            p => Some(p),
        });
        assert_eq!(kinds(&Report::new(file(), &v2)), ["version"]);

        let mut n = 0;
        let dropping = reencode(&bytes, |f| match f {
            Frame::Status(mut s) => {
                n += 5;
                s.dropped = n;
                Some(Frame::Status(s))
            }
            p => Some(p),
        });
        let r = Report::new(file(), &dropping);
        assert_eq!(kinds(&r), ["dropped"], "{}", r.text());
        let statuses = r.facts.status_frames as u32;
        assert!(r.faults[0]
            .what
            .contains(&format!("dropped {} pulses", 5 * (statuses - 1))));
    }

    #[test]
    fn the_link_search_names_silence_noise_and_an_unexpected_rate() {
        let probe = |baud, bytes, good| Probe {
            baud,
            bytes,
            good_frames: good,
            bad_frames: bytes / 20,
            seconds: 0.5,
        };
        let port = |probes: Vec<Probe>, found, asked| Link::Port {
            port: "/dev/ttyUSB0".into(),
            asked,
            probes,
            found,
            wall_seconds: 2.0,
            interrupted: false,
        };
        let silent = port(vec![probe(1_000_000, 0, 0), probe(115_200, 0, 0)], None, None);
        assert_eq!(Report::new(silent, &[]).faults[0].kind, "no-bytes");
        let noise = port(vec![probe(1_000_000, 900, 0)], None, None);
        let r = Report::new(noise, &[]);
        assert_eq!(kinds(&r), ["wrong-baud"]);
        assert!(r.faults[0].what.starts_with("900 bytes but no rate decodes"));
        let other = port(
            vec![probe(1_000_000, 900, 0), probe(115_200, 900, 80)],
            Some(115_200),
            None,
        );
        let r = Report::new(other, &stream(Vec::new()));
        assert_eq!(kinds(&r), ["wrong-baud"]);
        assert!(r.faults[0].fix.contains("--baud 115200"));
        assert!(r
            .text()
            .starts_with("lighthouse check: /dev/ttyUSB0 at 115,200 baud (tried 1,000,000: 0 intact/s"));
        assert_eq!(crate::check::link::thousands(2_000_000), "2,000,000");
        assert_eq!(crate::check::link::thousands(999), "999");
    }
}
