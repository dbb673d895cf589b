//! The `lighthouse` binary: parses arguments and hands them to the library.
//! Every failure becomes one `error: …` line and exit code 2.

use clap::error::ErrorKind;
use clap::Parser;

fn main() {
    keep_freed_memory();
    let cli = match lighthouse::cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => e.exit(),
        Err(e) if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
        Err(e) => {
            // clap explains over several lines and appends the usage; keep the explanation,
            // on one line, and point to --help for the rest.
            let text = e.render().to_string();
            let msg: Vec<&str> = text
                .lines()
                .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .collect();
            let msg = msg.join(" ");
            let msg = msg.strip_prefix("error: ").unwrap_or(&msg);
            eprintln!("error: {msg} (see --help)");
            std::process::exit(2);
        }
    };
    match lighthouse::cli::run(cli) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            std::process::exit(2);
        }
    }
}

/// Keeps freed memory in the process instead of handing it back to the kernel at once.
///
/// By default glibc gives every block above its mmap threshold (128 KiB, adapting up to
/// 32 MiB) its own mapping, unmapped on `free`, and trims the heap when 128 KiB lie free at its
/// top. The pipelines build and drop several megabytes of pulses, hits and samples per
/// recording, so each new buffer was faulted in afresh page by page, and with one recording per
/// core the two threads' faults and unmaps queue on the process's one memory map. With a
/// 64 MiB threshold and a 256 MiB trim the freed pages are reused: on the paper scene
/// `calibrate --validate` takes 28 % fewer page faults (23.8 k → 17.2 k) and 5–9 % less wall
/// time (`perf stat -r 12`, the same values given as `GLIBC_TUNABLES` against none, in
/// alternation, 2026-12-25; within the noise of `bench/baseline/time_baseline.py`). Set here,
/// in the binary, not in the library: it is the process's choice.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    // SAFETY: `mallopt` only sets two of the allocator's thresholds; it is called before any
    // other thread exists. A refusal (return value 0) leaves glibc's defaults, which work.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}

/// The error chain on one line, `outer: inner: cause`. A cause whose text is already in the
/// message is left out: library errors often say their source in their own message (`{path}:
/// {source}`), and `{:#}` would print it a second time.
fn one_line(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
        if text.is_empty() || msg.contains(&text) {
            continue;
        }
        if !msg.is_empty() {
            msg.push_str(": ");
        }
        msg.push_str(&text);
    }
    msg
}
