//! Closed spline interpolation and sampling throughput, to show it is O(n).
//!
//! Run: `cargo bench --bench spline`. Loops of 100, 10k and 100k points on an
//! unevenly spaced star; `smooth` is the periodic case (cyclic tridiagonal
//! solve), `corners` flags every 10th point (clamped pieces). Throughput is
//! in input points per second; `sample` evaluates 4 points per input point.

use std::f64::consts::TAU;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec2;
use xsect::geometry::spline::{interpolate_closed, Parametrization};

fn star_loop(n: usize) -> Vec<DVec2> {
    let gaps: Vec<f64> = (0..n).map(|i| 2.0 + (i as f64 * 2.399).sin()).collect();
    let total: f64 = gaps.iter().sum();
    let mut acc = 0.0;
    gaps.iter()
        .map(|g| {
            let a = TAU * acc / total;
            acc += g;
            DVec2::from_angle(a) * (100.0 + 20.0 * (7.0 * a).cos())
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("spline");
    for n in [100usize, 10_000, 100_000] {
        let pts = star_loop(n);
        let corners: Vec<bool> = (0..n).map(|i| i % 10 == 0).collect();
        group.throughput(Throughput::Elements(n as u64));
        if n >= 100_000 {
            group.sample_size(20);
        }
        for (kind, flags) in [("smooth", &[][..]), ("corners", &corners[..])] {
            group.bench_with_input(
                BenchmarkId::new(format!("interpolate/{kind}"), n),
                &pts,
                |b, pts| {
                    b.iter(|| {
                        interpolate_closed(black_box(pts), flags, Parametrization::Centripetal)
                    })
                },
            );
            group.bench_with_input(
                BenchmarkId::new(format!("interpolate+sample/{kind}"), n),
                &pts,
                |b, pts| {
                    b.iter(|| {
                        let s =
                            interpolate_closed(black_box(pts), flags, Parametrization::Centripetal);
                        s.map(|s| s.sample(4 * n))
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
