//! Waveforms of a stepped run of the real top level as a VCD file, to open in GTKWave when a
//! byte stream needs explaining.
//!
//! rust-hdl 0.46's own tracer (`write_vcd_header`, `write_vcd_dump`, `write_vcd_change`, as
//! `Simulation::run_traced` uses them) dumps every signal of every block in 1 ps units: on this
//! top level that includes the tick counter and its copies in every channel, all changing in
//! every cycle (some 150 MB per 10 ms at N = 4), and those counters are exactly the registers
//! the harness advances without stepping over quiet time, so such a dump would show them
//! jumping. Its probe keeps its writer private, so neither the selection nor the timescale can
//! be changed from outside. This module uses the same machinery on its own terms: rust-hdl's
//! `Probe` walk over the block tree, each signal's own `Atom::vcd` value, and the `vcd` crate
//! rust-hdl writes with, keeping the signals that explain the bytes (the ports, each channel's
//! conditioned input and capture, the FIFO, the framer, the UART) under the hierarchy's names.
//! None of them changes while the harness jumps, and a traced run jumps only once every other
//! register holds too ([`registers_hold`]), so every change carries its true time.
//!
//! Time: 0 is the power-up edge (tick −1), the rising edge of tick k is at (k + 1) clock
//! periods, and inputs change half a period before the edge that samples them. The file's last
//! timestamp is the end of the run's last cycle: the bytes the run returns are exactly those
//! whose stop bit ends by then.

use std::collections::HashMap;
use std::io::{self, Write};

use rust_hdl::prelude::*;

/// One traced signal: where rust-hdl's walk finds it, and how the VCD shows it.
struct Wanted {
    path: String,
    scope: String,
    name: &'static str,
    /// Low bits kept of a wider signal (the 32-bit sensor port of a smaller build).
    width: Option<usize>,
}

fn wanted(scope: &str, path: String, name: &'static str) -> Wanted {
    Wanted {
        path,
        scope: scope.to_string(),
        name,
        width: None,
    }
}

/// The traced signals, grouped by scope (top's own ports first).
fn signals(sensors: usize) -> Vec<Wanted> {
    let mut w = Vec::new();
    for name in ["reset_n", "sensors", "uart_tx", "led"] {
        w.push(wanted("top", format!("top.{name}"), name));
    }
    w[1].width = Some(sensors);
    w.push(wanted("reset_sync", "top.reset_sync.rst".into(), "rst"));
    for c in 0..sensors {
        let scope = format!("channel_{c}");
        // pin as wired, seen = synchronised and polarity-corrected, light = after the glitch
        // filter; pending = the slot holds a captured pulse; grant = the arbiter takes it.
        for name in ["pin", "seen", "light", "pending", "lost", "grant"] {
            w.push(wanted(&scope, format!("top.channels${c}.{name}"), name));
        }
    }
    let fifo = [
        ("push", "top.fifo.push"),
        ("rejected", "top.fifo.rejected"),
        ("fill_level", "top.fifo.write_logic.fill_level"),
        ("empty", "top.fifo.empty"),
        ("read", "top.fifo.read"),
    ];
    for (name, path) in fifo {
        w.push(wanted("fifo", path.into(), name));
    }
    w.push(wanted("drops", "top.drops.dropped".into(), "dropped"));
    w.push(wanted("status", "top.status.pending".into(), "pending"));
    let framer = [
        ("state", "top.framer.state.q"),
        ("is_status", "top.framer.is_status.q"),
        ("status_take", "top.framer.status_take"),
        ("uart_start", "top.framer.uart_start"),
        ("uart_data", "top.framer.uart_data"),
    ];
    for (name, path) in framer {
        w.push(wanted("framer", path.into(), name));
    }
    w.push(wanted("uart", "top.uart.busy.q".into(), "busy"));
    w.push(wanted("uart", "top.uart.ready".into(), "ready"));
    w
}

/// The names the VCD gives the traced signals, as `scope.name` under `top` (`top.uart_tx`,
/// `top.channel_0.light`, `top.framer.state`, …): what a reader of the file looks up.
pub fn traced_names(sensors: usize) -> Vec<String> {
    signals(sensors)
        .iter()
        .map(|s| match s.scope.as_str() {
            "top" => format!("top.{}", s.name),
            scope => format!("top.{scope}.{}", s.name),
        })
        .collect()
}

/// A signal's value as the VCD writes it.
#[derive(Clone, PartialEq)]
enum Val {
    Bits(Vec<vcd::Value>),
    Text(String),
}

fn val(v: VCDValue, width: Option<usize>) -> Val {
    match v {
        VCDValue::Single(b) => Val::Bits(vec![b]),
        VCDValue::Vector(mut bits) => {
            if let Some(w) = width {
                // Most significant bit first: keep the tail.
                bits.drain(..bits.len().saturating_sub(w));
            }
            Val::Bits(bits)
        }
        // An enum's variant name (`FramerState::Emit` reads better as `Emit`).
        VCDValue::String(s) => Val::Text(s.rsplit("::").next().unwrap_or(&s).to_string()),
        VCDValue::Composite(_) => Val::Text("?".into()),
    }
}

/// Full dotted path of every atom in the order rust-hdl's walk visits them.
#[derive(Default)]
struct Paths {
    scope: Vec<String>,
    atoms: Vec<(String, usize, bool)>,
}

impl Probe for Paths {
    fn visit_start_scope(&mut self, name: &str, _node: &dyn Block) {
        self.scope.push(name.to_string());
    }
    fn visit_start_namespace(&mut self, name: &str, _node: &dyn Block) {
        self.scope.push(name.to_string());
    }
    fn visit_atom(&mut self, name: &str, signal: &dyn Atom) {
        let d = signal.descriptor();
        let is_enum = matches!(d.kind, TypeKind::Enum(_));
        let width = match d.kind {
            TypeKind::Bits(w) | TypeKind::Signed(w) => w,
            _ => 1,
        };
        self.atoms
            .push((format!("{}.{name}", self.scope.join(".")), width, is_enum));
    }
    fn visit_end_namespace(&mut self, _name: &str, _node: &dyn Block) {
        self.scope.pop();
    }
    fn visit_end_scope(&mut self, _name: &str, _node: &dyn Block) {
        self.scope.pop();
    }
}

/// Reads the traced atoms in walk order; `slot[i]` is the trace slot of the i-th atom visited.
struct Sample<'a> {
    slot: &'a [Option<u32>],
    width: &'a [Option<usize>],
    index: usize,
    now: &'a mut [Option<Val>],
}

impl Probe for Sample<'_> {
    fn visit_atom(&mut self, _name: &str, signal: &dyn Atom) {
        if let Some(Some(s)) = self.slot.get(self.index) {
            let s = *s as usize;
            self.now[s] = Some(val(signal.vcd(), self.width[s]));
        }
        self.index += 1;
    }
}

/// Whether every register but the free-running counters holds its value at the next edge
/// (each `DFF`'s `d` equals its `q`). The harness's quiet test looks only at what decides the
/// bytes: it may jump while the framer, just back in Idle, still clears its CRC and position
/// registers, which changes no byte but would show those clears (and the byte on the UART's
/// data input) late. A traced run jumps only when this also holds.
pub(crate) fn registers_hold(top: &dyn Block) -> bool {
    let mut probe = Hold::default();
    top.accept("top", &mut probe);
    probe.holds
}

/// Walks the tree comparing each register's `d` with its `q` (visited in that order).
struct Hold {
    scope: Vec<String>,
    d: Option<VCDValue>,
    holds: bool,
}

impl Default for Hold {
    fn default() -> Self {
        Self {
            scope: Vec::new(),
            d: None,
            holds: true,
        }
    }
}

/// The registers that move during a jump (the harness advances them itself).
const FREE_RUNNING: [&[&str]; 2] = [&["top", "ticker", "counter"], &["top", "uart", "baud"]];

impl Probe for Hold {
    fn visit_start_scope(&mut self, name: &str, _node: &dyn Block) {
        self.scope.push(name.to_string());
    }
    fn visit_start_namespace(&mut self, name: &str, _node: &dyn Block) {
        self.scope.push(name.to_string());
    }
    fn visit_atom(&mut self, name: &str, signal: &dyn Atom) {
        if !self.holds {
            return;
        }
        match name {
            "d" => self.d = Some(signal.vcd()),
            "q" => {
                if let Some(d) = self.d.take() {
                    let free = FREE_RUNNING.iter().any(|p| self.scope == *p);
                    if !free && d != signal.vcd() {
                        self.holds = false;
                    }
                }
            }
            _ => self.d = None,
        }
    }
    fn visit_end_namespace(&mut self, _name: &str, _node: &dyn Block) {
        self.scope.pop();
    }
    fn visit_end_scope(&mut self, _name: &str, _node: &dyn Block) {
        self.scope.pop();
    }
}

/// Units of the VCD's time: nanoseconds when half a clock period is a whole number of them
/// (50 MHz: 10 ns), else picoseconds (rounded; 48 MHz: 10,417 ps).
fn timescale(clock_hz: u32) -> (vcd::TimescaleUnit, u64) {
    let hz = clock_hz as u64;
    if 500_000_000 % hz == 0 {
        (vcd::TimescaleUnit::NS, 500_000_000)
    } else {
        (vcd::TimescaleUnit::PS, 500_000_000_000)
    }
}

/// A VCD being written while the harness steps the top level: each sample writes the traced
/// signals that changed since the last one, under the time it is given.
pub(crate) struct Trace<W: Write> {
    vcd: vcd::Writer<W>,
    /// Trace slot of each atom in walk order.
    slot: Vec<Option<u32>>,
    width: Vec<Option<usize>>,
    ids: Vec<vcd::IdCode>,
    last: Vec<Option<Val>>,
    now: Vec<Option<Val>>,
    /// Time units per half clock period, times `clock_hz` (see `timescale`).
    half_period: (u64, u64),
    dumped: bool,
    error: Option<io::Error>,
}

impl<W: Write> Trace<W> {
    /// Writes the header for this top level (its walk gives the signals' places); a write
    /// error is kept for [`Trace::finish`] and the run goes on untraced.
    pub(crate) fn new(out: W, top: &dyn Block, sensors: usize, clock_hz: u32) -> Self {
        let mut vcd = vcd::Writer::new(out);
        let mut paths = Paths::default();
        top.accept("top", &mut paths);
        let (unit, per_half) = timescale(clock_hz);
        let mut slot = vec![None; paths.atoms.len()];
        let mut width = Vec::new();
        let header = write_header(&mut vcd, unit, &paths, &signals(sensors), &mut slot, &mut width);
        let (ids, error) = match header {
            Ok(ids) => (ids, None),
            Err(e) => (Vec::new(), Some(e)),
        };
        let n = ids.len();
        Self {
            vcd,
            slot,
            width,
            ids,
            last: vec![None; n],
            now: vec![None; n],
            half_period: (per_half, clock_hz as u64),
            dumped: false,
            error,
        }
    }

    /// Records the design's state at `half` half clock periods after the power-up edge.
    pub(crate) fn sample(&mut self, top: &dyn Block, half: u64) {
        if self.error.is_some() {
            return;
        }
        let mut probe = Sample {
            slot: &self.slot,
            width: &self.width,
            index: 0,
            now: &mut self.now,
        };
        top.accept("top", &mut probe);
        if let Err(e) = self.write_changes(half) {
            self.error = Some(e);
        }
    }

    fn write_changes(&mut self, half: u64) -> io::Result<()> {
        let time = self.time(half);
        let first = !self.dumped;
        let mut stamped = false;
        for s in 0..self.ids.len() {
            if self.now[s] == self.last[s] && !first {
                continue;
            }
            if !stamped {
                self.vcd.timestamp(time)?;
                if first {
                    self.vcd.begin(vcd::SimulationCommand::Dumpvars)?;
                }
                stamped = true;
            }
            let id = self.ids[s];
            match &self.now[s] {
                Some(Val::Bits(b)) if b.len() == 1 => self.vcd.change_scalar(id, b[0])?,
                Some(Val::Bits(b)) => self.vcd.change_vector(id, b)?,
                Some(Val::Text(t)) => self.vcd.change_string(id, t)?,
                None => {}
            }
            self.last[s] = self.now[s].clone();
        }
        if first && stamped {
            self.vcd.end()?;
        }
        self.dumped = true;
        Ok(())
    }

    /// Marks the end of the run at `half` (a last timestamp with no change, so a viewer shows
    /// the whole run and a reader knows which bytes finished), and gives the first write error
    /// of the run, if any; the caller flushes its writer.
    pub(crate) fn finish(mut self, half: u64) -> io::Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let time = self.time(half);
        self.vcd.timestamp(time)
    }

    fn time(&self, half: u64) -> u64 {
        let (per_half, hz) = self.half_period;
        ((half as u128 * per_half as u128 + hz as u128 / 2) / hz as u128) as u64
    }
}

/// The header: one scope per block under `top`, one variable per traced signal found in the
/// walk; fills each atom's trace slot and kept width, and gives the variables' codes.
fn write_header<W: Write>(
    vcd: &mut vcd::Writer<W>,
    unit: vcd::TimescaleUnit,
    paths: &Paths,
    wanted: &[Wanted],
    slot: &mut [Option<u32>],
    width: &mut Vec<Option<usize>>,
) -> io::Result<Vec<vcd::IdCode>> {
    let index: HashMap<&str, usize> = paths
        .atoms
        .iter()
        .enumerate()
        .map(|(i, (p, _, _))| (p.as_str(), i))
        .collect();
    vcd.version("lighthouse-gateware (rust-hdl 0.46 top level, harness trace)")?;
    vcd.comment(
        "time 0 = power-up edge (tick -1); the rising edge of tick k is at (k + 1) clock \
         periods; inputs change half a period before the edge that samples them",
    )?;
    vcd.timescale(1, unit)?;
    let mut ids = Vec::new();
    let mut open: Option<&str> = None;
    vcd.add_module("top")?;
    for w in wanted {
        // A signal the walk does not find (a renamed block) is left out; the tests list
        // every name the trace must have.
        let Some(&i) = index.get(w.path.as_str()) else {
            continue;
        };
        if w.scope != "top" && open != Some(&w.scope) {
            if open.is_some() {
                vcd.upscope()?;
            }
            vcd.add_module(&w.scope)?;
            open = Some(&w.scope);
        }
        let (_, bits, is_enum) = paths.atoms[i];
        let id = if is_enum {
            vcd.add_var(vcd::VarType::String, 1, w.name, None)?
        } else {
            vcd.add_wire(w.width.unwrap_or(bits) as u32, w.name)?
        };
        slot[i] = Some(ids.len() as u32);
        width.push(w.width);
        ids.push(id);
    }
    if open.is_some() {
        vcd.upscope()?;
    }
    vcd.upscope()?;
    vcd.enddefinitions()?;
    Ok(ids)
}

/// Why a traced run gave no waveform.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error(transparent)]
    Params(#[from] crate::ParamError),
    #[error("cannot write the waveform: {0}")]
    Io(#[from] io::Error),
}
