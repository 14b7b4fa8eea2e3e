//! Closed spline interpolation and sampling throughput, to show it is O(n).
//!
//! Run: `cargo bench --bench spline`. Loops of 100, 10k and 100k points on an
//! unevenly spaced star; `smooth` is the periodic case (cyclic tridiagonal
//! solve), `corners` flags every 10th point (clamped pieces). Throughput is
//! in input points per second; `sample` evaluates 4 points per input point.
//!
//! Time is the benchmark thread's **CPU time** (`CLOCK_THREAD_CPUTIME_ID`),
//! not wall time, so the figures are points/s per core even when the machine
//! is shared with other jobs (wall time under load would count the waiting).

use std::f64::consts::TAU;
use std::hint::black_box;

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec2;
use xsect::geometry::spline::{interpolate_closed, Parametrization};

/// CPU time consumed by the calling thread, in nanoseconds.
fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0;
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Criterion measurement: the benchmark thread's CPU time (formatted like durations).
struct ThreadCpuTime {
    wall: WallTime,
}

impl Measurement for ThreadCpuTime {
    type Intermediate = u64;
    type Value = u64;

    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        thread_cpu_ns().saturating_sub(start)
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        self.wall.formatter()
    }
}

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

fn bench(c: &mut Criterion<ThreadCpuTime>) {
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

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(ThreadCpuTime { wall: WallTime });
    targets = bench
}
criterion_main!(benches);
