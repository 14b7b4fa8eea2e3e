//! Extraction + spline throughput on generated slices (curve-like: a wall
//! band around a plate outline with four bores; area-like: the same plate
//! as a filled face with its wall bands), 10k, 100k and 1M points.
//!
//! ```text
//! cargo bench --bench geometry
//! ```

use std::f64::consts::TAU;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec2;
use xsect::geometry::{extract_outline, ExtractParams};

struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        (-2.0 * u.ln()).sqrt() * (TAU * self.uniform()).cos()
    }
}

const HOLES: [(f64, f64); 4] = [(20.0, 20.0), (80.0, 20.0), (20.0, 60.0), (80.0, 60.0)];

/// A point on the plate's boundary (100 x 80 rectangle, 4 bores r = 6),
/// uniform in arc length.
fn boundary_point(rng: &mut Rng) -> DVec2 {
    let rect = 360.0;
    let circ = TAU * 6.0;
    let s = rng.uniform() * (rect + 4.0 * circ);
    if s < rect {
        match s {
            s if s < 100.0 => DVec2::new(s, 0.0),
            s if s < 180.0 => DVec2::new(100.0, s - 100.0),
            s if s < 280.0 => DVec2::new(280.0 - s, 80.0),
            s => DVec2::new(0.0, 360.0 - s),
        }
    } else {
        let k = ((s - rect) / circ) as usize;
        let a = (s - rect - k as f64 * circ) / 6.0;
        let (cx, cy) = HOLES[k.min(3)];
        DVec2::new(cx + 6.0 * a.cos(), cy + 6.0 * a.sin())
    }
}

fn curve_like(n: usize) -> Vec<DVec2> {
    let mut rng = Rng(n as u64);
    (0..n)
        .map(|_| boundary_point(&mut rng) + DVec2::new(rng.normal(), rng.normal()) * 0.05)
        .collect()
}

fn area_like(n: usize) -> Vec<DVec2> {
    let mut rng = Rng(n as u64 + 7);
    let mut v = Vec::with_capacity(n);
    // 1/3 wall bands, 2/3 face
    while v.len() < n / 3 {
        v.push(boundary_point(&mut rng) + DVec2::new(rng.normal(), rng.normal()) * 0.05);
    }
    while v.len() < n {
        let p = DVec2::new(rng.uniform() * 100.0, rng.uniform() * 80.0);
        if HOLES
            .iter()
            .all(|&(x, y)| p.distance(DVec2::new(x, y)) > 6.0)
        {
            v.push(p + DVec2::new(rng.normal(), rng.normal()) * 0.05);
        }
    }
    v
}

fn bench(c: &mut Criterion) {
    let params = ExtractParams::default();
    let mut g = c.benchmark_group("extract_outline");
    g.sample_size(10);
    for &n in &[10_000usize, 100_000, 1_000_000] {
        for (kind, pts) in [("curve", curve_like(n)), ("area", area_like(n))] {
            let o = extract_outline(&pts, &params);
            assert_eq!(o.loops.len(), 5, "{kind} {n}: {} loops", o.loops.len());
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(BenchmarkId::new(kind, n), &pts, |b, pts| {
                b.iter(|| extract_outline(pts, &params))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
