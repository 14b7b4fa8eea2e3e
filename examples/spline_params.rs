//! Parametrization study for `xsect::geometry::spline::interpolate_closed`:
//! chord-length vs centripetal on points sampled from exact curves.
//!
//! Run: `cargo run --release --example spline_params`
//!
//! For every shape and sampling, the loop's points go through
//! `interpolate_closed`, the spline is sampled densely and compared with a
//! dense polyline of the true curve. Reported (all relative to the shape's
//! bounding-box diagonal):
//! * `max dev`: the symmetric Hausdorff distance spline <-> true curve;
//! * `outward`: the largest distance of a spline point *outside* the true
//!   shape (overshoot); `inward`: the same inside (undershoot / cut corners).
//!
//! Random samplings are repeated over 20 seeds; the table shows the worst seed.

use std::f64::consts::{PI, TAU};

use glam::DVec2;
use xsect::geometry::hull::outline_distance;
use xsect::geometry::spline::{interpolate_closed, Parametrization};

/// A tiny deterministic generator (xorshift64*), enough for a study.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A closed curve given by `f(s)`, `s` in `[0, 1)`, counter-clockwise.
struct Shape {
    name: &'static str,
    f: Box<dyn Fn(f64) -> DVec2>,
}

fn circle() -> Shape {
    Shape {
        name: "circle r=1",
        f: Box::new(|s| DVec2::from_angle(TAU * s)),
    }
}

fn ellipse() -> Shape {
    Shape {
        name: "ellipse 3x1",
        f: Box::new(|s| {
            let a = TAU * s;
            DVec2::new(3.0 * a.cos(), a.sin())
        }),
    }
}

fn star() -> Shape {
    Shape {
        name: "star r=1+0.3cos5θ",
        f: Box::new(|s| {
            let a = TAU * s;
            DVec2::from_angle(a) * (1.0 + 0.3 * (5.0 * a).cos())
        }),
    }
}

/// Rounded rectangle `w x h` with corner radius `r`, parametrized by arc length.
fn rounded_rect(w: f64, h: f64, r: f64) -> Shape {
    let (sx, sy) = (w - 2.0 * r, h - 2.0 * r);
    let arc = 0.5 * PI * r;
    let total = 2.0 * (sx + sy) + 4.0 * arc;
    Shape {
        name: "rounded rect 4x2 r=0.3",
        f: Box::new(move |s| {
            let mut d = s.rem_euclid(1.0) * total;
            // start at the middle of the bottom edge's left end, going counter-clockwise
            let centers = [
                DVec2::new(w / 2.0 - r, -h / 2.0 + r),
                DVec2::new(w / 2.0 - r, h / 2.0 - r),
                DVec2::new(-w / 2.0 + r, h / 2.0 - r),
                DVec2::new(-w / 2.0 + r, -h / 2.0 + r),
            ];
            let edges = [sx, sy, sx, sy];
            for k in 0..4 {
                let start_angle = -0.5 * PI + 0.5 * PI * k as f64;
                let dir = DVec2::from_angle(start_angle).perp();
                let edge_start = centers[(k + 3) % 4] + DVec2::from_angle(start_angle) * r;
                if d <= edges[k] {
                    return edge_start + dir * d;
                }
                d -= edges[k];
                if d <= arc {
                    return centers[k] + DVec2::from_angle(start_angle + d / r) * r;
                }
                d -= arc;
            }
            centers[3] + DVec2::from_angle(-0.5 * PI) * r
        }),
    }
}

/// Half disk of radius 1 (arc from (1, 0) to (-1, 0), closed by the diameter),
/// parametrized by arc length; its two corners are flagged.
fn d_shape() -> Shape {
    let total = PI + 2.0;
    Shape {
        name: "half disk (2 corners flagged)",
        f: Box::new(move |s| {
            let d = s.rem_euclid(1.0) * total;
            if d <= PI {
                DVec2::from_angle(d)
            } else {
                DVec2::new(-1.0 + (d - PI), 0.0)
            }
        }),
    }
}

/// Where the loop's points sit along the curve (values of `s`).
#[derive(Clone, Copy)]
enum Sampling {
    Uniform(usize),
    /// Gaps drawn uniformly in `[1, ratio]` (relative), random start.
    Uneven(usize, f64),
    /// As `Uneven`, plus uniform noise of ± `noise` × size on each coordinate.
    Noisy(usize, f64, f64),
    /// Half disk: the two corners plus `n` arc points, uniform (`false`) or
    /// with random gaps in `[1, 4]` (`true`).
    HalfDisk(usize, bool),
    /// Rounded rectangle as a hull would see it: `k + 1` points per quarter
    /// arc (both tangent points included), none inside the straight edges.
    HullOfRoundedRect(usize),
    /// The same with every straight edge split evenly into chords at most
    /// 3× the arc spacing (what a caller can do for long straight runs).
    HullOfRoundedRectSplit(usize),
}

impl Sampling {
    fn label(self) -> String {
        match self {
            Sampling::Uniform(n) => format!("uniform n={n}"),
            Sampling::Uneven(n, r) => format!("uneven n={n} gaps 1..{r}"),
            Sampling::Noisy(n, r, e) => format!("uneven n={n} gaps 1..{r}, noise ±{e}"),
            Sampling::HullOfRoundedRect(k) => format!("hull-like {k}/arc"),
            Sampling::HullOfRoundedRectSplit(k) => format!("hull-like {k}/arc, edges split"),
            Sampling::HalfDisk(n, false) => format!("uniform arc n={n}"),
            Sampling::HalfDisk(n, true) => format!("uneven arc n={n} gaps 1..4"),
        }
    }

    fn params(self, rng: &mut Rng) -> Vec<f64> {
        match self {
            Sampling::Uniform(n) => (0..n).map(|i| i as f64 / n as f64).collect(),
            Sampling::Uneven(n, ratio) | Sampling::Noisy(n, ratio, _) => {
                let gaps: Vec<f64> = (0..n)
                    .map(|_| 1.0 + (ratio - 1.0) * rng.next_f64())
                    .collect();
                let total: f64 = gaps.iter().sum();
                let start = rng.next_f64();
                let mut acc = 0.0;
                gaps.iter()
                    .map(|g| {
                        let s = start + acc / total;
                        acc += g;
                        s
                    })
                    .collect()
            }
            Sampling::HalfDisk(n, uneven) => {
                let arc = PI / (PI + 2.0);
                let gaps: Vec<f64> = (0..=n)
                    .map(|_| {
                        if uneven {
                            1.0 + 3.0 * rng.next_f64()
                        } else {
                            1.0
                        }
                    })
                    .collect();
                let total: f64 = gaps.iter().sum();
                let mut acc = 0.0;
                let mut out: Vec<f64> = gaps[..n]
                    .iter()
                    .map(|g| {
                        acc += g;
                        arc * acc / total
                    })
                    .collect();
                out.insert(0, 0.0);
                out.push(arc);
                out
            }
            Sampling::HullOfRoundedRect(k) | Sampling::HullOfRoundedRectSplit(k) => {
                let split = matches!(self, Sampling::HullOfRoundedRectSplit(_));
                // Same layout as rounded_rect(4, 2, 0.3).
                let (w, h, r) = (4.0, 2.0, 0.3);
                let (sx, sy) = (w - 2.0 * r, h - 2.0 * r);
                let arc = 0.5 * PI * r;
                let total = 2.0 * (sx + sy) + 4.0 * arc;
                let mut out = Vec::new();
                let mut d = 0.0;
                for e in [sx, sy, sx, sy] {
                    let pieces = if split {
                        (e / (3.0 * arc / k.max(1) as f64)).ceil().max(1.0) as usize
                    } else {
                        1
                    };
                    for j in 1..pieces {
                        out.push((d + e * j as f64 / pieces as f64) / total);
                    }
                    d += e;
                    let k = k.max(1);
                    for j in 0..=k {
                        out.push((d + arc * j as f64 / k as f64) / total);
                    }
                    d += arc;
                }
                out
            }
        }
    }

    fn random(self) -> bool {
        matches!(
            self,
            Sampling::Uneven(..) | Sampling::Noisy(..) | Sampling::HalfDisk(_, true)
        )
    }
}

fn inside(p: DVec2, poly: &[DVec2]) -> bool {
    let n = poly.len();
    let mut c = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            c = !c;
        }
    }
    c
}

#[derive(Default, Clone, Copy)]
struct Score {
    max_dev: f64,
    outward: f64,
    inward: f64,
    self_crossing: bool,
}

/// Proper crossing of segments `a`-`b` and `c`-`d`; near-collinear
/// configurations (orientation below rounding level) do not count.
fn segments_cross(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let o = |p: DVec2, q: DVec2, r: DVec2| (q - p).perp_dot(r - p);
    let tol = 1e-12 * (b - a).length_squared().max((d - c).length_squared());
    let (d1, d2) = (o(a, b, c), o(a, b, d));
    let (d3, d4) = (o(c, d, a), o(c, d, b));
    let clear = [d1, d2, d3, d4].iter().all(|v| v.abs() > tol);
    clear && d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// True when the closed polyline `p` crosses itself (O(n²), fine for a study).
fn self_crossing(p: &[DVec2]) -> bool {
    let n = p.len();
    (0..n).any(|i| {
        (i + 2..n)
            .any(|j| (j + 1) % n != i && segments_cross(p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]))
    })
}

fn score(shape: &Shape, pts: &[DVec2], corners: &[bool], param: Parametrization) -> Option<Score> {
    let spline = interpolate_closed(pts, corners, param).ok()?;
    let truth: Vec<DVec2> = (0..4000).map(|i| (shape.f)(i as f64 / 4000.0)).collect();
    let lo = truth.iter().fold(DVec2::INFINITY, |a, &p| a.min(p));
    let hi = truth.iter().fold(DVec2::NEG_INFINITY, |a, &p| a.max(p));
    let size = (hi - lo).length();
    let curve = spline.sample(4000);
    let mut sc = Score::default();
    for &p in &curve {
        let d = outline_distance(&truth, p);
        sc.max_dev = sc.max_dev.max(d);
        if inside(p, &truth) {
            sc.inward = sc.inward.max(d);
        } else {
            sc.outward = sc.outward.max(d);
        }
    }
    for &p in truth.iter().step_by(4) {
        sc.max_dev = sc.max_dev.max(outline_distance(&curve, p));
    }
    Some(Score {
        self_crossing: self_crossing(&spline.sample(800)),
        max_dev: sc.max_dev / size,
        outward: sc.outward / size,
        inward: sc.inward / size,
    })
}

fn main() {
    let shapes = [
        circle(),
        ellipse(),
        star(),
        rounded_rect(4.0, 2.0, 0.3),
        d_shape(),
    ];
    let samplings = [
        Sampling::Uniform(8),
        Sampling::Uniform(16),
        Sampling::Uniform(48),
        Sampling::Uneven(16, 4.0),
        Sampling::Uneven(48, 4.0),
        Sampling::Uneven(48, 10.0),
        Sampling::Noisy(48, 4.0, 0.002),
        Sampling::Noisy(200, 4.0, 0.002),
    ];
    println!(
        "| shape | sampling | chord max dev | chord outward | centripetal max dev | centripetal outward |"
    );
    println!("|---|---|---|---|---|---|");
    let mut wins = [0usize; 3];
    let mut rows: Vec<(String, String, Sampling, usize)> = Vec::new();
    for (si, shape) in shapes.iter().enumerate() {
        if shape.name.starts_with("half disk") {
            for sm in [
                Sampling::HalfDisk(3, false),
                Sampling::HalfDisk(8, false),
                Sampling::HalfDisk(8, true),
                Sampling::HalfDisk(24, true),
            ] {
                rows.push((shape.name.to_string(), sm.label(), sm, si));
            }
            continue;
        }
        for &sm in &samplings {
            rows.push((shape.name.to_string(), sm.label(), sm, si));
        }
        if shape.name.starts_with("rounded") {
            for k in [1, 2, 3, 5] {
                let sm = Sampling::HullOfRoundedRect(k);
                rows.push((shape.name.to_string(), sm.label(), sm, si));
            }
            for k in [1, 3, 5] {
                let sm = Sampling::HullOfRoundedRectSplit(k);
                rows.push((shape.name.to_string(), sm.label(), sm, si));
            }
        }
    }
    for (name, label, sm, si) in rows {
        let shape = &shapes[si];
        let seeds = if sm.random() { 20 } else { 1 };
        let mut worst = [Score::default(); 2];
        let mut failed = [0usize; 2];
        let mut crossings = [0usize; 2];
        for seed in 0..seeds {
            let mut rng =
                Rng(0x9E37_79B9_7F4A_7C15 ^ (seed as u64 + 1).wrapping_mul(0x1234_5678_9ABC_DEF1));
            let ss = sm.params(&mut rng);
            let mut pts: Vec<DVec2> = ss.iter().map(|&s| (shape.f)(s)).collect();
            if let Sampling::Noisy(_, _, e) = sm {
                let size = 2.0 * std::f64::consts::SQRT_2; // ~ every shape's diagonal
                for p in &mut pts {
                    *p += DVec2::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5) * (2.0 * e * size);
                }
            }
            let corners: Vec<bool> = match sm {
                Sampling::HalfDisk(..) => {
                    (0..ss.len()).map(|i| i == 0 || i + 1 == ss.len()).collect()
                }
                _ => Vec::new(),
            };
            for (k, param) in [Parametrization::ChordLength, Parametrization::Centripetal]
                .into_iter()
                .enumerate()
            {
                match score(shape, &pts, &corners, param) {
                    Some(sc) => {
                        worst[k].max_dev = worst[k].max_dev.max(sc.max_dev);
                        worst[k].outward = worst[k].outward.max(sc.outward);
                        worst[k].inward = worst[k].inward.max(sc.inward);
                        crossings[k] += sc.self_crossing as usize;
                    }
                    None => failed[k] += 1,
                }
            }
        }
        if worst[0].max_dev < 0.95 * worst[1].max_dev {
            wins[0] += 1;
        } else if worst[1].max_dev < 0.95 * worst[0].max_dev {
            wins[1] += 1;
        } else {
            wins[2] += 1;
        }
        let fail = |k: usize| {
            let mut f = String::new();
            if failed[k] > 0 {
                f += &format!(" ({} failed)", failed[k]);
            }
            if crossings[k] > 0 {
                f += &format!(" ({}/{seeds} self-crossing)", crossings[k]);
            }
            f
        };
        println!(
            "| {name} | {label} | {:.2e}{} | {:.2e} | {:.2e}{} | {:.2e} |",
            worst[0].max_dev,
            fail(0),
            worst[0].outward,
            worst[1].max_dev,
            fail(1),
            worst[1].outward
        );
    }
    println!(
        "\nlower max dev (by > 5 %): chord-length on {} rows, centripetal on {} rows, tie on {}",
        wins[0], wins[1], wins[2]
    );
}
