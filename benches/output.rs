//! Writer throughput: slices per second (and output bytes per second) of
//! every format, for slices of a plate with four holes (5 loops, 24-64
//! control points each) plus 2000 preview points per slice.
//!
//! `cargo bench --bench output`

use std::f64::consts::TAU;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use glam::{DVec2, DVec3};
use xsect::geometry::spline::{interpolate_closed, Parametrization};
use xsect::geometry::{Loop2, SliceOutline};
use xsect::output::{create, OutputFormat, OutputOptions};
use xsect::record::SliceRecord;
use xsect::slicing::SliceFrame;

const SLICES: usize = 200;

fn scene() -> Vec<(SliceRecord, Vec<DVec2>)> {
    (0..SLICES)
        .map(|i| {
            let t = i as f64 * 0.1;
            let frame = SliceFrame::new(DVec3::Z, t);
            let mk = |pts: Vec<DVec2>, corners: &[bool], hole: bool| Loop2 {
                closed: true,
                hole,
                spline: interpolate_closed(&pts, corners, Parametrization::Centripetal).unwrap(),
                feature_points: pts,
                gaps: Vec::new(),
                points: 1000,
            };
            let rect: Vec<DVec2> = (0..40)
                .map(|k| {
                    let s = k as f64 * 9.0;
                    if s < 100.0 {
                        DVec2::new(s, 0.0)
                    } else if s < 180.0 {
                        DVec2::new(100.0, s - 100.0)
                    } else if s < 280.0 {
                        DVec2::new(280.0 - s, 80.0)
                    } else {
                        DVec2::new(0.0, 360.0 - s)
                    }
                })
                .collect();
            let mut loops = vec![mk(rect, &[], false)];
            for c in [(20.0, 20.0), (80.0, 20.0), (80.0, 60.0), (20.0, 60.0)] {
                let circle = (0..24)
                    .map(|k| DVec2::from(c) + DVec2::from_angle(-TAU * k as f64 / 24.0) * 6.0)
                    .collect();
                loops.push(mk(circle, &[], true));
            }
            let outline = SliceOutline {
                loops,
                ..Default::default()
            };
            let rec =
                SliceRecord::from_outline(i as u64, &frame, [t - 0.05, t + 0.05], 5000, &outline);
            let pts = (0..2000)
                .map(|k| DVec2::new((k % 100) as f64, (k / 25) as f64))
                .collect();
            (rec, pts)
        })
        .collect()
}

fn writers(c: &mut Criterion) {
    let s = scene();
    let mut g = c.benchmark_group("write_200_slices");
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    g.throughput(Throughput::Elements(SLICES as u64));
    for format in OutputFormat::ALL {
        g.bench_function(format!("{format:?}"), |b| {
            b.iter_batched(
                || tempfile::tempdir().unwrap(),
                |dir| {
                    let mut sink =
                        create(format, dir.path(), &OutputOptions::default(), None).unwrap();
                    for (r, p) in &s {
                        sink.write_slice(r, if sink.wants_points() { p } else { &[] })
                            .unwrap();
                    }
                    sink.checkpoint().unwrap();
                    sink.finish().unwrap();
                    dir
                },
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, writers);
criterion_main!(benches);
