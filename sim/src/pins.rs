//! Faults between a sensor and its gateware input: what a bring-up check must recognise.
//!
//! The world model ends with the light each sensor's output shows on its pin; a real board
//! adds what the wiring does to it. A sensor that is unplugged, unpowered or broken leaves its
//! input dark; a shorted or saturated one holds it lit; a sensor module of the other polarity
//! (or a build with the wrong `active_high`) shows light exactly when there is none. These are
//! faults of the pins, so they are applied to the pin intervals, after the light and before
//! the gateware: the bytes show them only as the gateware reports them (a lit input, for one,
//! sends nothing at all, since a PULSE leaves only when its light ends).
//!
//! Scene syntax (`[[fault]]`, any number):
//!
//! ```toml
//! [[fault]]
//! channels = [2]        # gateware inputs (need not be sensors of the frame)
//! kind = "dark"         # "dark" | "lit" | "inverted"
//! from = 1.5            # world seconds from reset; default 0 (from power-on)
//! ```

use serde::{Deserialize, Serialize};

use crate::bytes::PinPulse;

/// What goes wrong on an input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PinFaultKind {
    /// The input never shows light (sensor unplugged, unpowered, output stuck at "dark").
    Dark,
    /// The input shows light all the time (output shorted to the "light" level, saturated).
    Lit,
    /// Light and dark swapped (a sensor of the other polarity than the build expects).
    Inverted,
}

/// One fault on some inputs, from some time on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinFault {
    pub channels: Vec<u8>,
    pub kind: PinFaultKind,
    /// World seconds from reset at which the fault begins.
    #[serde(default)]
    pub from: f64,
}

/// Applies `faults` to the pin intervals of a run (ticks; sorted by start and channel, as the
/// renderer makes them). `from_tick` turns a fault's world time into a tick; `until` is the
/// run's end: light that has not ended by then is given an end well after it, so the gateware
/// never sees it end.
pub fn apply(
    faults: &[PinFault],
    pulses: Vec<PinPulse>,
    from_tick: impl Fn(f64) -> u64,
    until: u64,
) -> Vec<PinPulse> {
    if faults.is_empty() {
        return pulses;
    }
    let forever = until.saturating_mul(2).max(until + (1 << 30));
    let mut by_channel: std::collections::BTreeMap<u8, Vec<(u64, u64)>> = Default::default();
    for p in &pulses {
        by_channel.entry(p.channel).or_default().push((p.start, p.end));
    }
    for f in faults {
        let at = from_tick(f.from);
        for &c in &f.channels {
            let v = by_channel.entry(c).or_default();
            let (before, after) = split_at(v, at);
            let mut out = before;
            match f.kind {
                PinFaultKind::Dark => {}
                PinFaultKind::Lit => out.push((at, forever)),
                PinFaultKind::Inverted => {
                    // Light wherever the input was dark from `at` on: the gaps between pulses.
                    let mut t = at;
                    for (s, e) in after {
                        if s > t {
                            out.push((t, s));
                        }
                        t = t.max(e);
                    }
                    out.push((t, forever));
                }
            }
            *v = out;
        }
    }
    let mut out: Vec<PinPulse> = by_channel
        .into_iter()
        .flat_map(|(channel, v)| {
            v.into_iter()
                .filter(|(s, e)| e > s)
                .map(move |(start, end)| PinPulse { channel, start, end })
        })
        .collect();
    out.sort_by_key(|p| (p.start, p.channel));
    out
}

/// Light on one input from one tick to another.
type Interval = (u64, u64);

/// The intervals before tick `at` (one straddling it cut there) and those from `at` on (one
/// straddling it cut to start there).
fn split_at(v: &[Interval], at: u64) -> (Vec<Interval>, Vec<Interval>) {
    let mut before = Vec::new();
    let mut after = Vec::new();
    for &(s, e) in v {
        if e <= at {
            before.push((s, e));
        } else if s >= at {
            after.push((s, e));
        } else {
            before.push((s, at));
            after.push((at, e));
        }
    }
    (before, after)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(channel: u8, start: u64, end: u64) -> PinPulse {
        PinPulse { channel, start, end }
    }

    fn fault(channels: &[u8], kind: PinFaultKind, from: f64) -> PinFault {
        PinFault {
            channels: channels.to_vec(),
            kind,
            from,
        }
    }

    #[test]
    fn each_kind_changes_only_its_channels_from_its_time() {
        let pulses = vec![p(0, 10, 20), p(1, 10, 20), p(0, 50, 60), p(1, 50, 60)];
        let tick = |s: f64| s as u64;
        let dark = apply(
            &[fault(&[1], PinFaultKind::Dark, 30.0)],
            pulses.clone(),
            tick,
            100,
        );
        assert_eq!(dark, vec![p(0, 10, 20), p(1, 10, 20), p(0, 50, 60)]);
        let lit = apply(&[fault(&[0], PinFaultKind::Lit, 15.0)], pulses.clone(), tick, 100);
        assert_eq!(lit[0], p(0, 10, 15));
        assert_eq!(lit[1], p(1, 10, 20));
        assert!(lit.iter().any(|q| q.channel == 0 && q.start == 15 && q.end > 100));
        assert_eq!(lit.iter().filter(|q| q.channel == 0).count(), 2);
        let inv = apply(&[fault(&[0], PinFaultKind::Inverted, 0.0)], pulses, tick, 100);
        let ch0: Vec<(u64, u64)> = inv
            .iter()
            .filter(|q| q.channel == 0)
            .map(|q| (q.start, q.end))
            .collect();
        assert_eq!(ch0[..2], [(0, 10), (20, 50)]);
        assert_eq!(ch0[2].0, 60);
        assert!(ch0[2].1 > 100);
    }

    #[test]
    fn scenes_take_faults_and_refuse_bad_ones() {
        let with =
            |extra: &str| crate::Scene::from_toml_str(&format!("{}\n{extra}", crate::scene::PAPER_TOML));
        let s = with("[[fault]]\nchannels = [1, 3]\nkind = \"lit\"\nfrom = 2.5").unwrap();
        assert_eq!(
            s.faults,
            [fault(&[1, 3], PinFaultKind::Lit, 2.5)],
            "parsed as written"
        );
        for (bad, says) in [
            ("[[fault]]\nchannels = []\nkind = \"dark\"", "channels is empty"),
            (
                "[[fault]]\nchannels = [4]\nkind = \"dark\"",
                "channel 4 is not an input",
            ),
            (
                "[[fault]]\nchannels = [0]\nkind = \"dark\"\nfrom = -1.0",
                "from -1",
            ),
            ("[[fault]]\nchannels = [0]\nkind = \"stuck\"", "unknown variant"),
        ] {
            let e = with(bad).unwrap_err().to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    /// What the docs promise: a lit input sends nothing (its light never ends), an inverted one
    /// sends the gaps, and the other inputs are untouched.
    #[test]
    fn through_the_gateware_a_lit_input_is_silent_and_an_inverted_one_long() {
        let params = crate::bytes::Params::with_sensors(3);
        let pulses: Vec<PinPulse> = (0..40u64)
            .flat_map(|k| (0..3).map(move |c| p(c, 100_000 + k * 400_000, 105_000 + k * 400_000)))
            .collect();
        let until = 20_000_000;
        let faulty = apply(
            &[
                fault(&[1], PinFaultKind::Lit, 0.0),
                fault(&[2], PinFaultKind::Inverted, 0.0),
            ],
            pulses,
            |s| s as u64,
            until,
        );
        let bytes = crate::bytes::make_bytes(&params, &faulty, until, crate::Backend::Model).unwrap();
        let (frames, _) = lighthouse_wire::decode_all(&bytes);
        let widths = |c: u8| -> Vec<u16> {
            frames
                .iter()
                .filter_map(|f| match f {
                    lighthouse_wire::Frame::Pulse(q) if q.channel == c => Some(q.width),
                    _ => None,
                })
                .collect()
        };
        assert_eq!(widths(0), vec![5_000; 40]);
        assert!(widths(1).is_empty());
        let inverted = widths(2);
        assert_eq!(
            inverted.len(),
            40,
            "the dark before each pulse, the last gap never ends"
        );
        assert!(inverted.iter().all(|&w| w == 0xFFFF), "{inverted:?}");
    }

    #[test]
    fn a_fault_on_an_input_without_a_sensor_applies_too() {
        let out = apply(
            &[fault(&[7], PinFaultKind::Lit, 0.0)],
            vec![p(0, 1, 2)],
            |s| s as u64,
            10,
        );
        assert_eq!(out.len(), 2);
        assert_eq!((out[0].channel, out[0].start), (7, 0));
    }
}
