//! The `lighthouse` binary: parses arguments and hands them to the library.
//! Every failure becomes one `error: …` line and exit code 2.

use clap::error::ErrorKind;
use clap::Parser;

/// mimalloc rather than the system's allocator. A calibration builds and drops tens of
/// megabytes of pulses, hits and samples per recording on every core, in hundreds of thousands
/// of small blocks (a window's hits, a sample's sensors and image points): with glibc's
/// `malloc` about a tenth of `calibrate --validate`'s time went to faulting those pages in, one
/// 4 KiB page at a time. mimalloc keeps per-thread free lists and on Linux backs its arenas
/// with transparent huge pages where the kernel allows them (`madvise` mode): on the paper
/// scene some 20 k page faults become a few hundred (`python3 bench/allocator.py`; figures in
/// the README). `MIMALLOC_ALLOW_THP=0` in the environment turns the huge pages off. Chosen here,
/// in the binary, not in the library: it is the process's choice.
#[cfg(not(feature = "system-allocator"))]
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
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
