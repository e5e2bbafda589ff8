//! Reading a synthetic C3D file written by bodykit's writer: 50 markers, 100k frames by
//! default (`BODYKIT_C3D_BENCH_FRAMES`), Intel floats, ~1% missing samples. The file is left
//! at `BODYKIT_C3D_BENCH_FILE` (default: temp dir) for `bench/peers/ezc3d_read.py`.

use std::path::PathBuf;

use bodykit_c3d::{write, C3d, Points, WriteOptions};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const MARKERS: usize = 50;

fn synthetic(frames: usize) -> Points {
    let positions = (0..MARKERS * frames)
        .map(|k| {
            let (t, i) = ((k / MARKERS) as f64, (k % MARKERS) as f64);
            if k % 97 == 0 {
                [f64::NAN; 3]
            } else {
                [
                    0.01 * i + (0.001 * t).sin(),
                    1.0 + (0.002 * t).cos(),
                    0.02 * i,
                ]
            }
        })
        .collect();
    Points::markers(
        (0..MARKERS).map(|i| format!("M{i:02}")).collect(),
        120.0,
        positions,
    )
}

fn bench(c: &mut Criterion) {
    let frames: usize = std::env::var("BODYKIT_C3D_BENCH_FRAMES")
        .ok()
        .and_then(|f| f.parse().ok())
        .unwrap_or(100_000);
    let path = std::env::var_os("BODYKIT_C3D_BENCH_FILE")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("bodykit-c3d-bench.c3d"));
    write(&path, &synthetic(frames), &WriteOptions::default()).unwrap();
    let bytes = std::fs::metadata(&path).unwrap().len();
    let mut group = c.benchmark_group("c3d_read");
    group.sample_size(10);
    group.throughput(Throughput::Bytes(bytes));
    group.bench_function(format!("{MARKERS}_markers_{frames}_frames"), |b| {
        b.iter(|| C3d::read(&path).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
