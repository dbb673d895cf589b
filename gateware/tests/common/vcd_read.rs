//! A test-only reader of the harness's VCD files (the `vcd` crate's parser), and a UART
//! receiver working on the waveform alone: what the waveform tests hold the file to. Also
//! included by the host's CLI test (`host/tests/simulate_vcd.rs`).
#![allow(dead_code)] // each test binary uses its own part

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

/// One VCD file, read: each variable's full dotted name and its changes in file time.
pub struct Waves {
    /// File time units per second (1e9 for `$timescale 1 ns`).
    pub units_per_second: u64,
    /// `top.channel_0.light` → its changes (time, value as text: "0", "1", "b0101", "Idle").
    pub changes: HashMap<String, Vec<(u64, String)>>,
    /// The last timestamp in the file.
    pub end: u64,
}

impl Waves {
    pub fn read(path: &Path) -> Waves {
        let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
        let mut parser = vcd::Parser::new(file);
        let header = parser.parse_header().unwrap();
        let (n, unit) = header.timescale.expect("no $timescale");
        let units_per_second = match unit {
            vcd::TimescaleUnit::S => 1,
            vcd::TimescaleUnit::MS => 1_000,
            vcd::TimescaleUnit::US => 1_000_000,
            vcd::TimescaleUnit::NS => 1_000_000_000,
            vcd::TimescaleUnit::PS => 1_000_000_000_000,
            vcd::TimescaleUnit::FS => 1_000_000_000_000_000,
        } / n as u64;
        let mut names = HashMap::new();
        fn walk(prefix: &str, items: &[vcd::ScopeItem], names: &mut HashMap<vcd::IdCode, String>) {
            for item in items {
                match item {
                    vcd::ScopeItem::Scope(s) => {
                        walk(&format!("{prefix}{}.", s.identifier), &s.children, names)
                    }
                    vcd::ScopeItem::Var(v) => {
                        names.insert(v.code, format!("{prefix}{}", v.reference));
                    }
                }
            }
        }
        walk("", &header.items, &mut names);
        let mut changes: HashMap<String, Vec<(u64, String)>> =
            names.values().map(|n| (n.clone(), Vec::new())).collect();
        let mut now = 0;
        for cmd in parser {
            let (id, text) = match cmd.unwrap() {
                vcd::Command::Timestamp(t) => {
                    assert!(t >= now, "time goes back: {t} after {now}");
                    now = t;
                    continue;
                }
                vcd::Command::ChangeScalar(id, v) => (id, v.to_string()),
                vcd::Command::ChangeVector(id, v) => (
                    id,
                    format!("b{}", v.iter().map(|b| b.to_string()).collect::<String>()),
                ),
                vcd::Command::ChangeString(id, s) => (id, s),
                _ => continue,
            };
            changes.get_mut(&names[&id]).unwrap().push((now, text));
        }
        Waves {
            units_per_second,
            changes,
            end: now,
        }
    }

    /// A one-bit signal's changes as (time, level).
    pub fn bit(&self, name: &str) -> Vec<(u64, bool)> {
        self.changes
            .get(name)
            .unwrap_or_else(|| panic!("no signal {name} in the VCD"))
            .iter()
            .map(|(t, v)| match v.as_str() {
                "1" => (*t, true),
                "0" => (*t, false),
                other => panic!("{name} at {t}: {other} is not a bit"),
            })
            .collect()
    }
}

/// The bytes on a UART line (8N1, idle high) from its changes alone, sampling each bit in its
/// middle at `bit` file time units per bit; a byte counts when its stop bit ends by `end`.
/// Panics on a missing stop bit.
pub fn uart_bytes(line: &[(u64, bool)], bit: u64, end: u64) -> Vec<u8> {
    let level = |t: u64| {
        let i = line.partition_point(|&(c, _)| c <= t);
        i == 0 || line[i - 1].1 // idle high before the first change
    };
    let mut bytes = Vec::new();
    let mut i = 0;
    while let Some(fall) = line[i..].iter().position(|&(_, v)| !v) {
        let start = line[i + fall].0;
        if start + 10 * bit > end {
            break;
        }
        let at = |n: u64| start + n * bit + bit / 2;
        assert!(!level(at(0)), "start bit at {start} too short");
        let value = (0..8).fold(0u8, |acc, n| acc | (level(at(n + 1)) as u8) << n);
        assert!(level(at(9)), "no stop bit in the byte starting at {start}");
        bytes.push(value);
        // The next start bit is the first fall after this stop bit's middle.
        i = line.partition_point(|&(t, _)| t <= at(9));
    }
    bytes
}

/// What GTKWave itself read from a VCD file.
pub struct GtkwaveFacts {
    /// Signal names without their bit ranges.
    pub names: Vec<String>,
    pub uart_tx: Vec<(u64, bool)>,
}

/// Runs `xvfb-run -a gtkwave -S script.tcl file.vcd` with a script that lists the signals and
/// the changes of `top.uart_tx`, then quits.
pub fn gtkwave_facts(vcd: &Path) -> GtkwaveFacts {
    let script = vcd.with_extension("tcl");
    std::fs::write(
        &script,
        "set n [gtkwave::getNumFacs]\n\
         for {set i 0} {$i < $n} {incr i} { puts \"fac [gtkwave::getFacName $i]\" }\n\
         puts \"uart_tx [gtkwave::signalChangeList top.uart_tx]\"\n\
         gtkwave::/File/Quit\n",
    )
    .unwrap();
    let out = Command::new("xvfb-run")
        .args(["-a", "gtkwave", "-S"])
        .arg(&script)
        .arg(vcd)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "gtkwave failed: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let names = stdout
        .lines()
        .filter_map(|l| l.strip_prefix("fac "))
        .map(|n| n.split('[').next().unwrap().to_string())
        .collect();
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("uart_tx "))
        .expect("no change list from gtkwave");
    let f: Vec<&str> = line.split_whitespace().collect();
    let uart_tx = f
        .chunks(2)
        .filter_map(|c| {
            // GTKWave ends the list with sentinels at the largest times.
            let t: u64 = c[0].parse().ok()?;
            (t < u64::MAX / 4).then(|| (t, c[1] == "1"))
        })
        .collect();
    GtkwaveFacts { names, uart_tx }
}
