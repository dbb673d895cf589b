//! The emitted Verilog under Icarus Verilog, as the co-simulation and the self-test tests run
//! it: one testbench that drives the sensor pins from a list of changes (and KEY1 in a
//! self-test build) and writes every UART byte with the tick of its start bit.

use std::path::Path;
use std::process::Command;

use lighthouse_gateware::{GatewareParams, PinPulse, PROJECT};

/// Drives the sensor pins from `stim.txt` (tick and pin word per change), KEY1 (in a build
/// with that port) held low until tick `@RELEASE@`, and writes each UART byte as its start
/// bit's tick, its value and its stop bit. Inputs change with the falling edge and settle
/// before the rising edge of tick k. `vvp sim.vvp +vcd` also dumps the board wrapper's ports
/// as icarus.vcd (rising edge of tick k at 20(k + 1) + 10 ns, 10 ns after the rust-hdl
/// waveform's).
const TESTBENCH: &str = r#"`timescale 1ns/1ps
module tb;
  reg clock = 0;
  reg reset_n = 1;
  reg key1_n = 0;
  reg [@MSB@:0] sensors = @IDLE@;
  wire uart_tx;
  wire [7:0] led;
  @PROJECT@ dut(.clock(clock), .reset_n(reset_n),@KEY1@ .sensors(sensors), .uart_tx(uart_tx), .led(led));
  integer k, fd_in, fd_out, r, next_t, t0, off, bitn, busy;
  reg [63:0] next_v;
  reg [7:0] val;
  initial if ($test$plusargs("vcd")) begin
    $dumpfile("icarus.vcd");
    $dumpvars(1, dut);
  end
  initial begin
    fd_in = $fopen("stim.txt", "r");
    fd_out = $fopen("bytes.txt", "w");
    r = $fscanf(fd_in, "%d %h\n", next_t, next_v);
    if (r != 2) next_t = -2;
    busy = 0;
    for (k = -1; k <= @UNTIL@; k = k + 1) begin
      if (k == @RELEASE@) key1_n = 1;
      while (next_t >= 0 && next_t <= k) begin
        sensors = next_v[@MSB@:0];
        r = $fscanf(fd_in, "%d %h\n", next_t, next_v);
        if (r != 2) next_t = -2;
      end
      #10 clock = 1;
      #5;
      if (k >= 0) begin
        if (busy == 0) begin
          if (uart_tx == 0) begin busy = 1; t0 = k; val = 0; end
        end else begin
          off = k - t0;
          if (off >= @HALF@ && (off - @HALF@) % @DIV@ == 0) begin
            bitn = (off - @HALF@) / @DIV@;
            if (bitn >= 1 && bitn <= 8 && uart_tx) val = val | (8'd1 << (bitn - 1));
            if (bitn == 9) begin
              $fwrite(fd_out, "%0d %0d %0d\n", t0, val, uart_tx);
              busy = 0;
            end
          end
        end
      end
      #5 clock = 0;
    end
    $fclose(fd_out);
    $finish;
  end
endmodule
"#;

/// Raw pin words (before polarity) at every tick where one changes.
pub fn pin_changes(p: &GatewareParams, pulses: &[PinPulse]) -> Vec<(u64, u64)> {
    let mut ticks: Vec<u64> = pulses.iter().flat_map(|q| [q.start, q.end]).collect();
    ticks.sort_unstable();
    ticks.dedup();
    let idle = idle_word(p);
    ticks
        .iter()
        .map(|&k| {
            let light = pulses
                .iter()
                .filter(|q| q.start <= k && k < q.end)
                .fold(0u64, |acc, q| acc | 1 << q.channel);
            (k, light ^ idle)
        })
        .collect()
}

/// The pins' word with no light (all high for active-low sensors).
fn idle_word(p: &GatewareParams) -> u64 {
    if p.active_high {
        0
    } else {
        (1u64 << p.sensors) - 1
    }
}

/// Runs `verilog` (a file in `dir`) under Icarus with `pulses` on the sensor pins and, when
/// `key1_release` is given (a self-test build, which has the port), KEY1 held until that tick.
/// Returns the UART bytes finished by `until`; a byte without its stop bit fails the test.
pub fn run(
    dir: &Path,
    verilog: &Path,
    p: &GatewareParams,
    pulses: &[PinPulse],
    key1_release: Option<u64>,
    until: u64,
) -> Vec<u8> {
    let stim: String = pin_changes(p, pulses)
        .iter()
        .map(|(k, v)| format!("{k} {v:x}\n"))
        .collect();
    std::fs::write(dir.join("stim.txt"), stim).unwrap();
    let tb = TESTBENCH
        .replace("@MSB@", &(p.sensors - 1).to_string())
        .replace("@IDLE@", &format!("{}'h{:x}", p.sensors, idle_word(p)))
        .replace("@PROJECT@", PROJECT)
        .replace(
            "@KEY1@",
            if key1_release.is_some() {
                " .key1_n(key1_n),"
            } else {
                ""
            },
        )
        .replace("@RELEASE@", &key1_release.map_or(-2, |t| t as i64).to_string())
        .replace("@UNTIL@", &until.to_string())
        .replace("@HALF@", &(p.divisor() / 2).to_string())
        .replace("@DIV@", &p.divisor().to_string());
    std::fs::write(dir.join("tb.v"), tb).unwrap();
    let run = |cmd: &mut Command, what: &str| {
        let out = cmd.current_dir(dir).output().unwrap();
        assert!(
            out.status.success(),
            "{what}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(
        Command::new("iverilog")
            .args(["-g2005", "-o", "sim.vvp", "tb.v"])
            .arg(verilog),
        "iverilog",
    );
    run(Command::new("vvp").args(["-n", "sim.vvp"]), "vvp");
    let text = std::fs::read_to_string(dir.join("bytes.txt")).unwrap();
    text.lines()
        .map(|l| {
            let f: Vec<u64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            assert_eq!(f[2], 1, "stop bit missing at tick {}", f[0]);
            (f[0], f[1] as u8)
        })
        .filter(|(t, _)| t - 1 + p.byte_ticks() <= until)
        .map(|(_, b)| b)
        .collect()
}
