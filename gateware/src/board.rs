//! The Terasic DE0-Nano as data, read from two tables in `constraints/` (the split litex-boards
//! makes between a board file's `_io`/`_connectors` and a design's pin requests):
//!
//! * `de0_nano_board.txt`: every board net the build may use with its FPGA pin, and every pin
//!   of the two 40-pin expansion headers with its net (power and ground included);
//! * `de0_nano_signals.txt`: which net each top-level signal of [`crate::PROJECT`] uses.
//!
//! The Quartus settings and the wiring README are generated from these lookups; no pin number
//! is computed or written down anywhere else.

use std::fmt;

const BOARD: &str = include_str!("../../constraints/de0_nano_board.txt");
const SIGNALS: &str = include_str!("../../constraints/de0_nano_signals.txt");

/// A pin of an expansion header: `JP1.29` is pin 29 of JP1.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct HeaderPin {
    /// `JP1` (GPIO_0) or `JP2` (GPIO_1).
    pub header: String,
    /// 1..=40, as printed next to the header.
    pub pin: u8,
}

impl fmt::Display for HeaderPin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} pin {}", self.header, self.pin)
    }
}

/// One line of `de0_nano_board.txt`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Net {
    /// Board net, e.g. `GPIO_0_D[7]`, `LED[3]`, `GND`.
    pub name: String,
    /// FPGA pin (`B5`), `None` for power and ground.
    pub fpga_pin: Option<String>,
    /// Header pin, `None` for nets that are not on a header.
    pub header: Option<HeaderPin>,
    /// Free text: what the net is (`5 V`, `input only`, …).
    pub note: String,
}

/// One line of `de0_nano_signals.txt`, with the net's pins looked up.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PinAssignment {
    /// Top-level port bit of [`crate::PROJECT`], e.g. `sensors[7]`.
    pub signal: String,
    /// FPGA pin.
    pub pin: String,
    /// Board net.
    pub board: String,
    /// Header pin of the net, if it is on a header.
    pub header: Option<HeaderPin>,
}

/// The lines of a table: `#` starts a comment line, blank lines are skipped, columns are
/// separated by white space and the last column (`columns`-th) takes the rest of the line.
fn rows(text: &str, columns: usize) -> impl Iterator<Item = Vec<&str>> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(move |l| {
            let mut out = Vec::with_capacity(columns);
            let mut rest = l;
            while out.len() + 1 < columns {
                let Some((head, tail)) = rest.split_once(char::is_whitespace) else {
                    break;
                };
                out.push(head);
                rest = tail.trim_start();
            }
            if !rest.is_empty() {
                out.push(rest);
            }
            out
        })
}

fn none_if_dash(s: &str) -> Option<&str> {
    (s != "-").then_some(s)
}

fn parse_header_pin(s: &str) -> Result<HeaderPin, String> {
    let (header, pin) = s
        .split_once('.')
        .ok_or_else(|| format!("header pin {s:?} is not HEADER.PIN"))?;
    let pin = pin
        .parse()
        .map_err(|_| format!("header pin {s:?}: {pin:?} is not a number"))?;
    Ok(HeaderPin {
        header: header.into(),
        pin,
    })
}

/// Parses a board table (net, FPGA pin, header pin, optional note).
fn parse_board(text: &str) -> Result<Vec<Net>, String> {
    rows(text, 4)
        .map(|f| {
            if f.len() < 3 {
                return Err(format!("board line {f:?} has fewer than 3 columns"));
            }
            Ok(Net {
                name: f[0].into(),
                fpga_pin: none_if_dash(f[1]).map(Into::into),
                header: none_if_dash(f[2]).map(parse_header_pin).transpose()?,
                note: f.get(3).copied().unwrap_or("").into(),
            })
        })
        .collect()
}

/// Parses a signal table (signal, net, optional note) against the board's nets.
fn parse_signals(text: &str, nets: &[Net]) -> Result<Vec<PinAssignment>, String> {
    rows(text, 3)
        .map(|f| {
            if f.len() < 2 {
                return Err(format!("signal line {f:?} has fewer than 2 columns"));
            }
            let net = nets
                .iter()
                .find(|n| n.name == f[1])
                .ok_or_else(|| format!("signal {}: no board net {}", f[0], f[1]))?;
            let pin = net
                .fpga_pin
                .clone()
                .ok_or_else(|| format!("signal {}: net {} has no FPGA pin", f[0], f[1]))?;
            Ok(PinAssignment {
                signal: f[0].into(),
                pin,
                board: net.name.clone(),
                header: net.header.clone(),
            })
        })
        .collect()
}

/// Every line of `constraints/de0_nano_board.txt`, in order.
pub fn nets() -> Vec<Net> {
    parse_board(BOARD).unwrap_or_else(|e| panic!("constraints/de0_nano_board.txt: {e}"))
}

/// Every line of `constraints/de0_nano_signals.txt`, in order, with its pins.
pub fn pin_map() -> Vec<PinAssignment> {
    parse_signals(SIGNALS, &nets()).unwrap_or_else(|e| panic!("constraints/de0_nano_signals.txt: {e}"))
}

/// The pins of `header` that carry the net `name` (e.g. every `GND` pin of JP2), ascending.
pub fn header_pins_of(name: &str, header: &str) -> Vec<u8> {
    let mut pins: Vec<u8> = nets()
        .into_iter()
        .filter(|n| n.name == name)
        .filter_map(|n| n.header.filter(|h| h.header == header).map(|h| h.pin))
        .collect();
    pins.sort_unstable();
    pins
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    /// The DE0-Nano user manual's figure of a 40-pin header, written as a rule: GPIO index D[i]
    /// on pin 1 (i = 0), 3 (i = 1), i + 3 (2..=7), i + 5 (8..=23), i + 7 (24..=33). An oracle
    /// for the table, independent of how the table was written.
    fn manual_header_pin(i: usize) -> usize {
        match i {
            0 => 1,
            1 => 3,
            2..=7 => i + 3,
            8..=23 => i + 5,
            _ => i + 7,
        }
    }

    #[test]
    fn every_header_pin_appears_once_with_the_manuals_layout() {
        let nets = nets();
        for (gpio, jp) in [(0, "JP1"), (1, "JP2")] {
            let mut seen = HashSet::new();
            for n in nets
                .iter()
                .filter(|n| n.header.as_ref().is_some_and(|h| h.header == jp))
            {
                let pin = n.header.as_ref().unwrap().pin;
                assert!((1..=40).contains(&pin), "{n:?}");
                assert!(seen.insert(pin), "{jp} pin {pin} twice");
            }
            assert_eq!(seen.len(), 40, "{jp}");
            for i in 0..34 {
                let name = format!("GPIO_{gpio}_D[{i}]");
                let n = nets.iter().find(|n| n.name == name).unwrap();
                assert_eq!(
                    n.header,
                    Some(HeaderPin {
                        header: jp.into(),
                        pin: manual_header_pin(i) as u8
                    }),
                    "{name}"
                );
            }
            assert_eq!(header_pins_of(&format!("GPIO_{gpio}_IN[0]"), jp), [2]);
            assert_eq!(header_pins_of(&format!("GPIO_{gpio}_IN[1]"), jp), [4]);
            assert_eq!(header_pins_of("VCC5", jp), [11]);
            assert_eq!(header_pins_of("VCC3P3", jp), [29]);
            assert_eq!(header_pins_of("GND", jp), [12, 30]);
        }
    }

    #[test]
    fn fpga_pins_are_unique_and_power_has_none() {
        let nets = nets();
        let mut pins = HashSet::new();
        for n in &nets {
            match &n.fpga_pin {
                Some(p) => assert!(pins.insert(p.clone()), "FPGA pin {p} twice"),
                None => assert!(["VCC5", "VCC3P3", "GND"].contains(&n.name.as_str()), "{n:?}"),
            }
        }
        // Spot checks against shared/boards/de0-nano.md.
        let pin = |name: &str| nets.iter().find(|n| n.name == name).unwrap().fpga_pin.clone();
        assert_eq!(pin("CLOCK_50").as_deref(), Some("R8"));
        assert_eq!(pin("KEY[0]").as_deref(), Some("J15"));
        assert_eq!(pin("LED[7]").as_deref(), Some("L3"));
        assert_eq!(pin("GPIO_0_D[33]").as_deref(), Some("B12"));
        assert_eq!(pin("GPIO_1_IN[1]").as_deref(), Some("R9"));
        assert_eq!(pin("GPIO_1_D[0]").as_deref(), Some("F13"));
    }

    #[test]
    fn pin_map_is_complete_and_unique() {
        let map = pin_map();
        assert_eq!(map.len(), 1 + 2 + 8 + 1 + 32);
        let mut pins: Vec<_> = map.iter().map(|p| p.pin.clone()).collect();
        pins.sort();
        pins.dedup();
        assert_eq!(pins.len(), map.len(), "a pin is assigned twice");
        for (k, p) in map
            .iter()
            .filter(|p| p.signal.starts_with("sensors["))
            .enumerate()
        {
            assert_eq!(p.signal, format!("sensors[{k}]"));
            assert_eq!(p.board, format!("GPIO_0_D[{k}]"));
        }
    }

    #[test]
    fn malformed_tables_are_refused_with_the_line() {
        assert!(parse_board("X R8\n").unwrap_err().contains("fewer than 3"));
        assert!(parse_board("X R8 JP1\n").unwrap_err().contains("HEADER.PIN"));
        assert!(parse_board("X R8 JP1.x\n").unwrap_err().contains("not a number"));
        let nets = parse_board("A R8 - note with spaces\nG - JP1.12\n").unwrap();
        assert_eq!(nets[0].note, "note with spaces");
        assert!(parse_signals("clock B\n", &nets)
            .unwrap_err()
            .contains("no board net B"));
        assert!(parse_signals("gnd G\n", &nets)
            .unwrap_err()
            .contains("no FPGA pin"));
    }
}
