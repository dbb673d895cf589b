//! Quartus project for the DE0-Nano: the Verilog (`emit.rs`), the templates in
//! `constraints/`, and the pins of the board tables (`board.rs`).
//!
//! All files are first written under temporary names and renamed at the end, so an
//! interrupted or failed run never leaves a half-written project behind.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use lighthouse_wire::{PULSE_WIRE_LEN, STATUS_PERIOD_BITS, STATUS_WIRE_LEN};

use crate::board::{self, PinAssignment};
use crate::emit::{verilog, EmitError, PROJECT};
use crate::{GatewareParams, SelfTestMode};

const QSF: &str = include_str!("../../constraints/de0_nano.qsf.in");
const SDC: &str = include_str!("../../constraints/de0_nano.sdc.in");
const QPF: &str = include_str!("../../constraints/de0_nano.qpf.in");

/// Pulses per second an LH1 base station gives each sensor: one sync pulse and at most one
/// sweep pulse per 8.333 ms window (wire-format spec, "Bandwidth").
pub const LH1_PULSES_PER_SENSOR_S: u64 = 240;

/// Pins this build uses: everything but the sensor inputs beyond the channel count, and KEY1
/// only in a self-test build.
fn used_pins(params: &GatewareParams) -> Vec<PinAssignment> {
    board::pin_map()
        .into_iter()
        .filter(|p| p.signal != "key1_n" || params.self_test != SelfTestMode::Off)
        .filter(|p| {
            match p
                .signal
                .strip_prefix("sensors[")
                .and_then(|s| s.strip_suffix(']'))
            {
                Some(i) => i.parse::<usize>().is_ok_and(|i| i < params.sensors),
                None => true,
            }
        })
        .collect()
}

fn summary(p: &GatewareParams) -> String {
    let self_test = match p.self_test {
        SelfTestMode::Off => "",
        SelfTestMode::Key1 => ", self-test pattern while KEY1 is held",
        SelfTestMode::Always => ", self-test pattern always (sensor pins not read)",
    };
    format!(
        "{} sensors, {} baud (divisor {}), {}, FIFO {} pulses, glitch filter {} ticks, clock {} Hz{self_test}",
        p.sensors,
        p.baud,
        p.divisor(),
        if p.active_high {
            "active-high inputs"
        } else {
            "active-low inputs"
        },
        p.fifo_depth(),
        p.glitch_ticks,
        p.clock_hz
    )
}

fn fill(template: &str, params: &GatewareParams) -> String {
    template
        .replace("@PROJECT@", PROJECT)
        .replace("@SUMMARY@", &summary(params))
        .replace("@DIVISOR@", &params.divisor().to_string())
}

fn qsf(params: &GatewareParams) -> String {
    let mut pins = String::new();
    for p in used_pins(params) {
        let _ = writeln!(pins, "set_location_assignment PIN_{} -to {}", p.pin, p.signal);
        let _ = writeln!(
            pins,
            "set_instance_assignment -name IO_STANDARD \"3.3-V LVTTL\" -to {}",
            p.signal
        );
    }
    if !params.active_high {
        pins.push_str("# Active-low sensors: an unplugged input reads high, i.e. dark.\n");
        for i in 0..params.sensors {
            let _ = writeln!(
                pins,
                "set_instance_assignment -name WEAK_PULL_UP_RESISTOR ON -to sensors[{i}]"
            );
        }
    }
    fill(QSF, params).replace("@PINS@\n", &pins)
}

/// The timing constraints; KEY1 of a self-test build enters a two-flop synchroniser too.
fn sdc(params: &GatewareParams) -> String {
    let mut s = fill(SDC, params);
    if params.self_test != SelfTestMode::Off {
        s.push_str("# Self-test build: KEY1 enters a two-flop synchroniser as KEY0 does.\nset_false_path -from [get_ports {key1_n}]\n");
    }
    s
}

/// Bytes per second one sensor lit by one LH1 base station puts on the wire.
fn bytes_per_sensor_station() -> u64 {
    LH1_PULSES_PER_SENSOR_S * PULSE_WIRE_LEN as u64
}

/// Sensors × base stations the link carries: every sensor lit by a station sends
/// [`LH1_PULSES_PER_SENSOR_S`] PULSE frames per second; a STATUS frame every
/// 2^STATUS_PERIOD_BITS ticks takes its share first.
pub fn sustained_sensor_stations(params: &GatewareParams) -> u64 {
    let bytes_per_s = params.clock_hz as f64 / params.byte_ticks() as f64;
    let status = STATUS_WIRE_LEN as f64 * params.clock_hz as f64 / (1u64 << STATUS_PERIOD_BITS) as f64;
    ((bytes_per_s - status) / bytes_per_sensor_station() as f64).floor() as u64
}

/// `1,234,567`.
fn thousands(n: u64) -> String {
    let digits = n.to_string().into_bytes();
    let groups: Vec<String> = digits
        .rchunks(3)
        .rev()
        .map(|g| String::from_utf8_lossy(g).into_owned())
        .collect();
    groups.join(",")
}

/// `12`, `12 and 30`, `2, 4 and 6`; `or` instead of `and` with `word`.
fn list(pins: &[u8], word: &str) -> String {
    match pins {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!(
            "{} {word} {last}",
            init.iter().map(u8::to_string).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// What the pins of `header` that carry no GPIO data line are (`pins 2 and 4 are input only,
/// pin 11 is 5 V, …`), from the notes of the board table, in pin order.
fn header_roles(header: &str) -> String {
    let mut roles: Vec<(String, Vec<u8>)> = Vec::new();
    let mut nets: Vec<_> = board::nets()
        .into_iter()
        .filter(|n| !n.note.is_empty())
        .filter_map(|n| Some((n.header.filter(|h| h.header == header)?.pin, n.note)))
        .collect();
    nets.sort();
    for (pin, note) in nets {
        match roles.iter_mut().find(|(r, _)| *r == note) {
            Some((_, pins)) => pins.push(pin),
            None => roles.push((note, vec![pin])),
        }
    }
    roles
        .iter()
        .map(|(note, pins)| {
            let (noun, verb) = if pins.len() == 1 {
                ("pin", "is")
            } else {
                ("pins", "are")
            };
            format!("{noun} {} {verb} {note}", list(pins, "and"))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The header of a top-level signal (`JP1` for the sensors), if it is on one.
fn header_of(signal: &str) -> Option<String> {
    board::pin_map()
        .into_iter()
        .find(|p| p.signal == signal)
        .and_then(|p| p.header)
        .map(|h| h.header)
}

fn readme(params: &GatewareParams) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# {PROJECT}: lighthouse capture gateware for the Terasic DE0-Nano\n"
    );
    let _ = writeln!(s, "Generated by `lighthouse gateware`: {}.\n", summary(params));
    let _ = writeln!(s, "## Build\n\n```sh\nquartus_sh --flow compile {PROJECT}\n```\n");
    let _ = writeln!(
        s,
        "then program `output_files/{PROJECT}.sof` with `quartus_pgm -m jtag -o \"p;output_files/{PROJECT}.sof\"`.\n"
    );
    let _ = writeln!(s, "## Wiring\n");
    let (jp1, jp2) = (header_roles("JP1"), header_roles("JP2"));
    let roles = if jp1 == jp2 {
        format!("On both headers {jp1}.")
    } else {
        format!("On JP1 {jp1}; on JP2 {jp2}.")
    };
    let _ = writeln!(
        s,
        "Header pins follow the DE0-Nano user manual's figure of the 40-pin expansion headers \
         (GPIO_0 = JP1, GPIO_1 = JP2), as lighthouse-gateware's `constraints/de0_nano_board.txt` \
         lists them. {roles} Check the manual of your board revision before wiring.\n"
    );
    let _ = writeln!(
        s,
        "| signal | FPGA pin | board net | header pin |\n|---|---|---|---|"
    );
    for p in used_pins(params) {
        let header = p
            .header
            .as_ref()
            .map_or_else(|| "on board".to_string(), ToString::to_string);
        let _ = writeln!(s, "| `{}` | {} | {} | {} |", p.signal, p.pin, p.board, header);
    }
    let sensors = header_of("sensors[0]").unwrap_or_default();
    let uart = board::pin_map()
        .into_iter()
        .find(|p| p.signal == "uart_tx")
        .and_then(|p| p.header);
    let (uart_header, uart_pin) = uart.map_or((String::new(), 0), |h| (h.header, h.pin));
    let _ = writeln!(
        s,
        "\nPower the sensors from 3.3 V ({sensors} pin {}) and ground ({sensors} pin {}). Connect \
         the USB-serial adapter's RX to `uart_tx` ({uart_header} pin {uart_pin}) and its ground to \
         {uart_header} pin {}; use a 3.3 V adapter. Sensor inputs are {}.\n",
        list(&board::header_pins_of("VCC3P3", &sensors), "or"),
        list(&board::header_pins_of("GND", &sensors), "or"),
        list(&board::header_pins_of("GND", &uart_header), "or"),
        if params.active_high {
            "active-high (high while light is seen)"
        } else {
            "active-low, as the TS3633-CM1 drives them (low while light is seen)"
        }
    );
    let _ = writeln!(
        s,
        "## LEDs\n\nLED[k] (k = 0..6) lights for 42–84 ms after light on any channel c with \
         c mod 7 = k. LED[7] stays on after the first dropped pulse until KEY0 resets the board.\n"
    );
    if params.self_test != SelfTestMode::Off {
        s.push_str(&self_test_section(params));
    }
    let _ = writeln!(
        s,
        "## Bandwidth\n\nAt {} baud the link carries {} bytes/s; an LH1 base station gives every \
         sensor {} pulses/s ({} bytes/s), so this build sustains {} sensor × base-station \
         pairs (e.g. {} sensors with one base station).\n",
        params.baud,
        params.clock_hz as u64 / params.byte_ticks(),
        LH1_PULSES_PER_SENSOR_S,
        thousands(bytes_per_sensor_station()),
        sustained_sensor_stations(params),
        sustained_sensor_stations(params).min(params.sensors as u64)
    );
    s
}

/// The generated README's section on the self-test pattern, from its definition.
fn self_test_section(params: &GatewareParams) -> String {
    use lighthouse_lh1::selftest::{SELF_TEST, SELF_TEST_ID};
    use lighthouse_lh1::Axis;
    let (when, hold) = if params.self_test == SelfTestMode::Always {
        ("always (the sensor pins are not read)", "")
    } else {
        ("while KEY1 is held", " while KEY1 is held")
    };
    let deg = |axis, c| SELF_TEST.angle(axis, c).to_degrees();
    let last = params.sensors as u8 - 1;
    format!(
        "## Self-test\n\nIn this build the self-test pattern drives every channel {when}: one LH1 \
         base station in mode A, OOTX id 0x{SELF_TEST_ID:08X}, a window of {} ticks, channel c swept \
         at θ = {:.3}° + c·{:.3}° and φ = {:.3}° + c·{:.3}° (channel {last}: θ = {:.3}°, φ = {:.3}°). \
         It enters before the synchronisers, as pin levels of this build's polarity. Record at least \
         8 s{hold} (`lighthouse record --port PORT --out selftest.lhs --seconds 10`): \
         `lighthouse decode selftest.lhs` then ends with `self-test pattern: OK, …`.\n\n",
        SELF_TEST.window_ticks(),
        deg(Axis::Theta, 0),
        deg(Axis::Theta, 1) - deg(Axis::Theta, 0),
        deg(Axis::Phi, 0),
        deg(Axis::Phi, 1) - deg(Axis::Phi, 0),
        deg(Axis::Theta, last),
        deg(Axis::Phi, last),
    )
}

/// Writes `<PROJECT>.v/.qpf/.qsf/.sdc` and `README.md` into `dir`; returns their paths.
pub fn write_project(params: &GatewareParams, dir: &Path) -> Result<Vec<PathBuf>, EmitError> {
    params.validate()?;
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| EmitError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let files = [
        (format!("{PROJECT}.v"), verilog(params)?),
        (format!("{PROJECT}.qpf"), fill(QPF, params)),
        (format!("{PROJECT}.qsf"), qsf(params)),
        (format!("{PROJECT}.sdc"), sdc(params)),
        ("README.md".to_string(), readme(params)),
    ];
    let mut staged = Vec::new();
    for (name, text) in &files {
        let tmp = dir.join(format!(".{name}.tmp"));
        if let Err(e) = std::fs::write(&tmp, text) {
            for (t, _) in &staged {
                let _ = std::fs::remove_file(t);
            }
            return Err(EmitError::Io { path: tmp, source: e });
        }
        staged.push((tmp, dir.join(name)));
    }
    let mut out = Vec::new();
    for (tmp, dest) in staged {
        std::fs::rename(&tmp, &dest).map_err(io(&dest))?;
        out.push(dest);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_self_test_build_assigns_key1_and_says_what_it_generates() {
        let mut p = GatewareParams::with_sensors(4);
        let plain = qsf(&p);
        assert!(!plain.contains("key1_n") && !sdc(&p).contains("key1_n"));
        p.self_test = SelfTestMode::Key1;
        let q = qsf(&p);
        assert!(q.contains("set_location_assignment PIN_E1 -to key1_n"), "{q}");
        // Only the KEY1 lines and the summary differ from the build without self-test.
        let extra: Vec<&str> = q.lines().filter(|l| !plain.lines().any(|m| m == *l)).collect();
        assert_eq!(extra.len(), 3, "{extra:?}");
        assert!(sdc(&p).contains("set_false_path -from [get_ports {key1_n}]"));
        let r = readme(&p);
        assert!(
            r.contains("## Self-test") && r.contains("0x5E1F7E57") && r.contains("| `key1_n` | E1 |"),
            "{r}"
        );
        assert!(r.contains("θ = -4.387° + c·0.225°"), "{r}");
    }

    #[test]
    fn project_files_are_complete() {
        let p = GatewareParams::with_sensors(8);
        let dir = tempfile::tempdir().unwrap();
        let files = write_project(&p, dir.path()).unwrap();
        assert_eq!(files.len(), 5);
        let qsf = std::fs::read_to_string(dir.path().join(format!("{PROJECT}.qsf"))).unwrap();
        assert!(qsf.contains("set_global_assignment -name DEVICE EP4CE22F17C6"));
        assert!(qsf.contains(&format!("TOP_LEVEL_ENTITY {PROJECT}")));
        assert!(qsf.contains("set_location_assignment PIN_R8 -to clock"));
        assert!(qsf.contains("PIN_B5 -to sensors[7]"));
        assert!(!qsf.contains("sensors[8]"));
        assert_eq!(
            qsf.matches("IO_STANDARD \"3.3-V LVTTL\" -to").count(),
            8 + 1 + 1 + 8 + 1
        );
        let sdc = std::fs::read_to_string(dir.path().join(format!("{PROJECT}.sdc"))).unwrap();
        assert!(sdc.contains("create_clock -name clock_50 -period 20.000 [get_ports {clock}]"));
        let readme = std::fs::read_to_string(dir.path().join("README.md")).unwrap();
        assert!(readme.contains("quartus_sh --flow compile"));
        assert!(
            readme.contains("| `sensors[7]` | B5 | GPIO_0_D[7] | JP1 pin 10 |"),
            "{readme}"
        );
        let v = std::fs::read_to_string(dir.path().join(format!("{PROJECT}.v"))).unwrap();
        assert!(v.contains(&format!("module {PROJECT}(")));
        assert!(v.contains("input wire [7:0] sensors"));
        // No temporary file is left.
        assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".tmp")));
    }

    /// The .qsf of every build is the one the old pin map (a table of FPGA pins plus header
    /// arithmetic in this file) gave before the board tables replaced it: three kept in full in
    /// `tests/golden/`, all 64 builds (N × polarity) as one FNV-1a digest of their texts.
    #[test]
    fn qsf_is_the_same_as_before_the_board_tables() {
        let build = |sensors, active_high| {
            qsf(&GatewareParams {
                sensors,
                active_high,
                ..Default::default()
            })
        };
        assert_eq!(build(4, false), include_str!("../tests/golden/n4_low.qsf"));
        assert_eq!(build(32, false), include_str!("../tests/golden/n32_low.qsf"));
        assert_eq!(build(16, true), include_str!("../tests/golden/n16_high.qsf"));
        let mut h = 0xcbf2_9ce4_8422_2325_u64;
        for n in 1..=32 {
            for active_high in [false, true] {
                for b in build(n, active_high).bytes() {
                    h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
                }
            }
        }
        assert_eq!(h, 0x75be_1bd8_db2f_7b73);
    }

    #[test]
    fn bandwidth_figures_come_from_the_wire_lengths() {
        assert_eq!(bytes_per_sensor_station(), 2_640);
        assert_eq!(thousands(2_640), "2,640");
        assert_eq!(thousands(100_000), "100,000");
        assert_eq!(thousands(7), "7");
        // 1 Mbaud: 100,000 bytes/s less 18 bytes per 2^23 ticks carry 37 pairs.
        assert_eq!(sustained_sensor_stations(&GatewareParams::default()), 37);
    }

    #[test]
    fn header_roles_are_read_from_the_board_table() {
        let roles = header_roles("JP1");
        assert_eq!(
            roles,
            "pins 2 and 4 are input only, pin 11 is 5 V, pins 12 and 30 are ground, pin 29 is 3.3 V"
        );
        assert_eq!(header_roles("JP2"), roles);
        assert_eq!(list(&[12, 30], "or"), "12 or 30");
        assert_eq!(list(&[2, 4, 6], "and"), "2, 4 and 6");
    }

    #[test]
    fn refuses_bad_parameters_without_writing() {
        let dir = tempfile::tempdir().unwrap();
        let p = GatewareParams {
            baud: 1_500_000,
            ..Default::default()
        };
        assert!(matches!(write_project(&p, dir.path()), Err(EmitError::Params(_))));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
