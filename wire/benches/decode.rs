//! Stream-decoding throughput on the shared test vectors (MB/s is bytes / time), beside a
//! named baseline measured in the same run.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lighthouse_wire::EventDecoder;
use std::hint::black_box;

fn vector_bytes() -> Vec<u8> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/vectors/swivel-paper");
    let mut all = Vec::new();
    for leg in ["l1", "l2", "l3", "l4"] {
        all.extend(
            std::fs::read(format!("{dir}/swivel-{leg}.lhs")).expect("shared vectors beside the repository"),
        );
    }
    all
}

fn bench(c: &mut Criterion) {
    let bytes = vector_bytes();
    let mut g = c.benchmark_group("wire");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("decode_events_swivel_paper", |b| {
        b.iter(|| {
            let mut d = EventDecoder::new();
            let mut n = 0u64;
            d.push(black_box(&bytes), |_| n += 1);
            d.finish();
            black_box(n)
        })
    });
    // Baseline: the least any decoder must do, finding the frame delimiters. The ratio of the
    // two throughputs is the cost of de-stuffing, checking and parsing on top of that.
    g.bench_function("baseline_split_on_delimiters", |b| {
        b.iter(|| {
            black_box(
                black_box(&bytes)
                    .split(|&x| x == 0)
                    .filter(|f| !f.is_empty())
                    .count(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
