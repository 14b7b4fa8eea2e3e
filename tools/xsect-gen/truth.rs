//! Exact cross-sections of the shapes, as polygons in the slice frame.
//!
//! The section is contoured from the shape's exact signed distance function
//! (`sdf`) by marching squares on a grid of step `resolution`, offset by an
//! irrational fraction of a step so grid nodes never sit on a face. Every
//! vertex is then bisected onto the exact boundary (to ~1e-12 units), and
//! runs of collinear vertices are merged, so straight edges are exact and
//! arcs are sampled at about `resolution`. Corners between two straight
//! edges, which marching squares cuts, are restored exactly: the two edge
//! lines are intersected and the intersection is kept when it lies on the
//! exact boundary (|sdf| < 1e-7). Area errors are then those of the arc
//! polygons only (relative ~ resolution² / (12 r²)).
//!
//! Frames are `xsect::slicing::SliceFrame::new(normal, at)` (right-handed,
//! u × v = normal): z → (x, y), x → (y, z), y → (z, x); oblique normals get
//! the same frame the pipeline uses. Outer loops run counterclockwise in
//! (u, v), holes clockwise.

use std::collections::HashMap;

use glam::{DVec2, DVec3};
use xsect::slicing::SliceFrame;

use crate::sdf::ShapeKind;

/// One closed loop of a section.
#[derive(Debug, Clone)]
pub struct TruthLoop {
    /// Vertices in (u, v), not repeating the first.
    pub points: Vec<[f64; 2]>,
    /// Signed area (positive counterclockwise = outer boundary).
    pub area: f64,
}

impl TruthLoop {
    /// True for a hole (clockwise loop).
    pub fn is_hole(&self) -> bool {
        self.area < 0.0
    }
}

/// A shape's section by the plane `p · normal = at`.
#[derive(Debug, Clone)]
pub struct Section {
    /// The slice frame (origin on the plane).
    pub frame: SliceFrame,
    /// Plane position along the unit normal.
    pub at: f64,
    /// Boundary sampling step.
    pub resolution: f64,
    /// Loops: outer boundaries first (largest first), then holes.
    pub loops: Vec<TruthLoop>,
}

/// The plane-coordinate box covering the shape's bbox, and the range of
/// heights of the bbox along the normal.
fn extent(kind: ShapeKind, frame: &SliceFrame) -> ([f64; 4], [f64; 2]) {
    let (lo, hi) = kind.bbox();
    let mut e = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut t = [f64::INFINITY, f64::NEG_INFINITY];
    for c in 0..8 {
        let p = DVec3::new(
            if c & 1 == 0 { lo[0] } else { hi[0] },
            if c & 2 == 0 { lo[1] } else { hi[1] },
            if c & 4 == 0 { lo[2] } else { hi[2] },
        );
        let q = frame.project(p);
        e = [e[0].min(q.x), e[1].max(q.x), e[2].min(q.y), e[3].max(q.y)];
        let h = frame.height(p);
        t = [t[0].min(h), t[1].max(h)];
    }
    (e, t)
}

fn shoelace(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    let mut a = 0.0;
    for i in 0..n {
        let (q, r) = (p[i], p[(i + 1) % n]);
        a += q[0] * r[1] - r[0] * q[1];
    }
    0.5 * a
}

/// Drops vertices that lie on the straight line through their neighbours.
fn merge_collinear(pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(pts.len());
    let straight = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        let (d1, d2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
        let cross = d1[0] * d2[1] - d1[1] * d2[0];
        let dot = d1[0] * d2[0] + d1[1] * d2[1];
        let l = (d1[0].hypot(d1[1])) * (d2[0].hypot(d2[1]));
        dot > 0.0 && cross.abs() <= 1e-9 * l
    };
    for p in pts {
        while out.len() >= 2 && straight(out[out.len() - 2], out[out.len() - 1], p) {
            out.pop();
        }
        out.push(p);
    }
    // wrap-around
    while out.len() >= 3 && straight(out[out.len() - 2], out[out.len() - 1], out[0]) {
        out.pop();
    }
    while out.len() >= 3 && straight(out[out.len() - 1], out[0], out[1]) {
        out.remove(0);
    }
    out
}

/// Replaces each short run of vertices between two long straight edges (a
/// corner cut by marching squares) by the edges' intersection, when that lies
/// on the boundary (`on_boundary`) within `3 h` of the run.
fn restore_corners(
    pts: Vec<[f64; 2]>,
    h: f64,
    on_boundary: impl Fn([f64; 2]) -> bool,
) -> Vec<[f64; 2]> {
    let n = pts.len();
    if n < 4 {
        return pts;
    }
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let long: Vec<usize> = (0..n)
        .filter(|&i| dist(pts[i], pts[(i + 1) % n]) > 2.5 * h)
        .collect();
    if long.len() < 2 {
        return pts;
    }
    let mut out = Vec::with_capacity(n);
    for k in 0..long.len() {
        let (i, j) = (long[k], long[(k + 1) % long.len()]);
        // the run: vertices i+1 ..= j (cyclic)
        let len = (j + n - i) % n;
        let run: Vec<[f64; 2]> = (1..=len).map(|m| pts[(i + m) % n]).collect();
        let mut replaced = false;
        if (2..=4).contains(&run.len()) {
            let (p1, d1) = (pts[i], sub(pts[(i + 1) % n], pts[i]));
            let (p2, d2) = (pts[j], sub(pts[(j + 1) % n], pts[j]));
            let den = d1[0] * d2[1] - d1[1] * d2[0];
            if den.abs() > 1e-12 * (d1[0].hypot(d1[1]) * d2[0].hypot(d2[1])) {
                let w = sub(p2, p1);
                let t = (w[0] * d2[1] - w[1] * d2[0]) / den;
                let x = [p1[0] + t * d1[0], p1[1] + t * d1[1]];
                let near = dist(x, run[0]) < 3.0 * h && dist(x, run[run.len() - 1]) < 3.0 * h;
                if near && on_boundary(x) {
                    out.push(x);
                    replaced = true;
                }
            }
        }
        if !replaced {
            out.extend_from_slice(&run);
        }
    }
    out
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// Number of grid nodes [`section`] evaluates for this frame and resolution.
pub fn grid_nodes(kind: ShapeKind, frame: &SliceFrame, resolution: f64) -> f64 {
    let (e, _) = extent(kind, frame);
    ((e[1] - e[0] + 2.0) / resolution + 3.0) * ((e[3] - e[2] + 2.0) / resolution + 3.0)
}

/// Computes the section of `kind` by the plane of `frame`.
pub fn section(kind: ShapeKind, frame: &SliceFrame, resolution: f64) -> Section {
    let (e, trange) = extent(kind, frame);
    let at = frame.height(frame.origin);
    let h = resolution;
    let mut loops = Vec::new();
    if at > trange[0] && at < trange[1] {
        let f = |u: f64, v: f64| kind.sdf(frame.lift(DVec2::new(u, v)).to_array());
        let u0 = e[0] - 1.0 - 0.318_29 * h;
        let v0 = e[2] - 1.0 - 0.271_33 * h;
        let nu = ((e[1] - e[0] + 2.0) / h).ceil() as usize + 2;
        let nv = ((e[3] - e[2] + 2.0) / h).ceil() as usize + 2;
        let node = |i: usize, j: usize| (u0 + i as f64 * h, v0 + j as f64 * h);
        // crossing point on the grid edge between two nodes, bisected on the sign
        let cross = |a: (f64, f64), b: (f64, f64)| {
            let (mut p, mut q) = (a, b); // p inside, q outside
            if f(p.0, p.1) >= 0.0 {
                std::mem::swap(&mut p, &mut q);
            }
            for _ in 0..60 {
                let m = (0.5 * (p.0 + q.0), 0.5 * (p.1 + q.1));
                if (p.0 - q.0).abs() + (p.1 - q.1).abs() < 1e-13 {
                    break;
                }
                if f(m.0, m.1) < 0.0 {
                    p = m;
                } else {
                    q = m;
                }
            }
            [0.5 * (p.0 + q.0), 0.5 * (p.1 + q.1)]
        };
        let hid = |i: usize, j: usize| ((j * nu + i) as u64) << 1;
        let vid = |i: usize, j: usize| (((j * nu + i) as u64) << 1) | 1;
        let mut next: HashMap<u64, u64> = HashMap::new();
        let mut at_edge: HashMap<u64, [f64; 2]> = HashMap::new();
        let mut row0: Vec<bool> = (0..nu)
            .map(|i| {
                let (u, v) = node(i, 0);
                f(u, v) < 0.0
            })
            .collect();
        for j in 0..nv - 1 {
            let row1: Vec<bool> = (0..nu)
                .map(|i| {
                    let (u, v) = node(i, j + 1);
                    f(u, v) < 0.0
                })
                .collect();
            for i in 0..nu - 1 {
                let c = [row0[i], row0[i + 1], row1[i + 1], row1[i]];
                if c.iter().all(|&x| x) || c.iter().all(|&x| !x) {
                    continue;
                }
                // edges in counterclockwise walk order, each from corner k to k+1
                let edges = [hid(i, j), vid(i + 1, j), hid(i, j + 1), vid(i, j)];
                let ends = [
                    (node(i, j), node(i + 1, j)),
                    (node(i + 1, j), node(i + 1, j + 1)),
                    (node(i + 1, j + 1), node(i, j + 1)),
                    (node(i, j + 1), node(i, j)),
                ];
                let mut exits = Vec::new();
                let mut entries = Vec::new();
                for k in 0..4 {
                    let (a, b) = (c[k], c[(k + 1) % 4]);
                    if a != b {
                        at_edge
                            .entry(edges[k])
                            .or_insert_with(|| cross(ends[k].0, ends[k].1));
                        if a {
                            exits.push(k);
                        } else {
                            entries.push(k);
                        }
                    }
                }
                if exits.len() == 1 {
                    next.insert(edges[exits[0]], edges[entries[0]]);
                } else {
                    // saddle: the centre decides whether the inside corners connect
                    let (cu, cv) = node(i, j);
                    let centre_in = f(cu + 0.5 * h, cv + 0.5 * h) < 0.0;
                    for &e in &exits {
                        let partner = if centre_in {
                            // next entry along the walk
                            *entries.iter().find(|&&k| k > e).unwrap_or(&entries[0])
                        } else {
                            // previous entry along the walk
                            *entries
                                .iter()
                                .rev()
                                .find(|&&k| k < e)
                                .unwrap_or(&entries[entries.len() - 1])
                        };
                        next.insert(edges[e], edges[partner]);
                    }
                }
            }
            row0 = row1;
        }
        // chain the segments into loops
        let mut starts: Vec<u64> = next.keys().copied().collect();
        starts.sort_unstable();
        let mut seen = std::collections::HashSet::new();
        for s in starts {
            if seen.contains(&s) {
                continue;
            }
            let mut pts = Vec::new();
            let mut e = s;
            loop {
                if !seen.insert(e) {
                    break;
                }
                if let Some(p) = at_edge.get(&e) {
                    pts.push(*p);
                }
                match next.get(&e) {
                    Some(&n) => e = n,
                    None => break,
                }
            }
            let pts = merge_collinear(pts);
            let pts = restore_corners(pts, h, |x| f(x[0], x[1]).abs() < 1e-7);
            let pts = merge_collinear(pts);
            if pts.len() >= 3 {
                let area = shoelace(&pts);
                loops.push(TruthLoop { points: pts, area });
            }
        }
        loops.sort_by(|a, b| {
            a.is_hole()
                .cmp(&b.is_hole())
                .then(b.area.abs().total_cmp(&a.area.abs()))
        });
    }
    Section {
        frame: *frame,
        at,
        resolution,
        loops,
    }
}

impl Section {
    /// Net area (outer areas minus hole areas).
    pub fn area(&self) -> f64 {
        self.loops.iter().map(|l| l.area).sum()
    }

    /// The JSON printed by `xsect-gen truth`.
    pub fn to_json(&self, kind: ShapeKind) -> serde_json::Value {
        let f = &self.frame;
        let axis_name = if f.normal == DVec3::X {
            serde_json::json!("x")
        } else if f.normal == DVec3::Y {
            serde_json::json!("y")
        } else if f.normal == DVec3::Z {
            serde_json::json!("z")
        } else {
            serde_json::json!(f.normal.to_array())
        };
        let loops: Vec<serde_json::Value> = self
            .loops
            .iter()
            .map(|l| {
                serde_json::json!({
                    "hole": l.is_hole(),
                    "area": l.area.abs(),
                    "points": l.points,
                })
            })
            .collect();
        serde_json::json!({
            "shape": kind.name(),
            "axis": axis_name,
            "at": self.at,
            "frame": {
                "origin": f.origin.to_array(),
                "normal": f.normal.to_array(),
                "u": f.u.to_array(),
                "v": f.v.to_array(),
            },
            "resolution": self.resolution,
            "area": self.area(),
            "outer_loops": self.loops.iter().filter(|l| !l.is_hole()).count(),
            "holes": self.loops.iter().filter(|l| l.is_hole()).count(),
            "loops": loops,
        })
    }
}
