//! LH1 decoding throughput (bytes of recording per second, down to per-station samples) on the
//! swivel-paper vectors and on the real two-station recording, beside the previous decoder
//! (`previous/`, frozen) on the same bytes in the same run.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;

mod previous;

fn read(path: &str) -> Vec<u8> {
    std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../").to_string() + path)
        .expect("data/ in the repository")
}

fn swivel_paper() -> Vec<u8> {
    let mut all = Vec::new();
    for leg in ["l1", "l2", "l3", "l4"] {
        all.extend(read(&format!("data/vectors/swivel-paper/swivel-{leg}.lhs")));
    }
    all
}

/// The real tracker recording as the import makes it (pulses in order of end, STATUS every 2^23
/// ticks at 48 MHz), built here from its raw pulses so the bench needs no host crate.
fn real_tracker() -> Vec<u8> {
    use std::io::Read;
    let gz = read("data/real/libsurvive-lh1/T20.rec.gz");
    let mut text = String::new();
    flate2::read::GzDecoder::new(&gz[..])
        .read_to_string(&mut text)
        .expect("gzip");
    let mut pulses = Vec::new();
    let mut latest: Option<u64> = None;
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() == 6 && f[2] == "C" {
            let (Ok(channel), Ok(t), Ok(len)) =
                (f[3].parse::<u8>(), f[4].parse::<u32>(), f[5].parse::<u32>())
            else {
                continue;
            };
            let rise = match latest {
                None => t as u64,
                Some(l) => (l as i64 + t.wrapping_sub(l as u32) as i32 as i64) as u64,
            };
            latest = Some(latest.map_or(rise, |l| l.max(rise)));
            pulses.push(lighthouse_wire::Pulse {
                channel,
                rise,
                width: len.min(u16::MAX as u32) as u16,
            });
        }
    }
    lighthouse_wire::recording::encode_pulses(&pulses, 48_000_000, 32)
}

fn bench(c: &mut Criterion) {
    for (name, bytes) in [
        ("swivel_paper", swivel_paper()),
        ("real_two_stations", real_tracker()),
    ] {
        let mut g = c.benchmark_group(format!("decode/{name}"));
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_function("decoder", |b| {
            b.iter(|| {
                let d = lighthouse_decode::decode_recording(black_box(&bytes));
                let s = d.station_samples(&Default::default(), &[]);
                black_box((d.hits.len(), s.samples.len()))
            })
        });
        // Baseline: the decoder before the corrected contract, on the same bytes.
        g.bench_function("baseline_previous_decoder", |b| {
            b.iter(|| {
                let d = previous::decode_recording(black_box(&bytes));
                black_box((d.hits.len(), d.samples))
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
