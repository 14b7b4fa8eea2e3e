//! Shapes as unions of analytic surface patches that can be sampled
//! area-uniformly, whole or restricted to a parameter-space cell.
//!
//! Each patch has a 2D parameter domain `[s0, s1] x [t0, t1]`, an exact area
//! for any parameter rectangle, and a sampler that is uniform in surface area
//! within such a rectangle. Splitting domains into small cells is what lets
//! the generator emit spatially ordered clouds in constant memory.

use std::f64::consts::{PI, TAU};

use crate::rng::Rng;
use crate::sdf::*;

/// A parameter-space rectangle `[s0, s1, t0, t1]`.
pub type Rect = [f64; 4];

/// A point on a patch and its outward unit normal.
#[derive(Debug, Clone, Copy)]
pub struct Surf {
    /// Position.
    pub pos: [f64; 3],
    /// Outward unit normal.
    pub normal: [f64; 3],
}

/// A hole cut through a planar face, in the face's (a, b) coordinates.
#[derive(Debug, Clone, Copy)]
pub enum Hole {
    /// A disc (centre a, centre b, radius).
    Circle(f64, f64, f64),
    /// A rectangle [a0, a1, b0, b1].
    Rect(Rect),
}

/// One analytic piece of a shape's surface.
///
/// For an axis `k`, the in-plane axes are `a = (k + 1) % 3`, `b = (k + 2) % 3`.
#[derive(Debug, Clone)]
pub enum Patch {
    /// Face `x_k = at`, the rectangle `[a0, a1] x [b0, b1]` minus disjoint holes
    /// inside it. Parameters (a, b).
    Plane {
        /// Normal axis.
        k: usize,
        /// Position along the normal axis.
        at: f64,
        /// +1 or -1: which way the outward normal points.
        sign: f64,
        /// The outer rectangle.
        rect: Rect,
        /// Holes (disjoint, inside `rect`).
        holes: Vec<Hole>,
    },
    /// Flat ring `x_k = at`, radii [r0, r1] around (ca, cb). Parameters (rho, theta).
    Annulus {
        /// Normal axis.
        k: usize,
        /// Position along the normal axis.
        at: f64,
        /// Direction of the outward normal.
        sign: f64,
        /// Centre in (a, b).
        c: [f64; 2],
        /// Inner radius.
        r0: f64,
        /// Outer radius.
        r1: f64,
    },
    /// Cylinder wall along axis `k`. Parameters (theta, h).
    Cylinder {
        /// Axis.
        k: usize,
        /// Centre in (a, b).
        c: [f64; 2],
        /// Radius.
        r: f64,
        /// Extent along the axis.
        h: [f64; 2],
        /// True when the normal points away from the axis (a post), false for a hole.
        outward: bool,
    },
    /// Whole sphere. Parameters (polar angle from +z, azimuth).
    Sphere {
        /// Centre.
        c: [f64; 3],
        /// Radius.
        r: f64,
    },
    /// Whole torus around axis `k`. Parameters (tube angle, ring angle).
    Torus {
        /// Axis of revolution.
        k: usize,
        /// Centre.
        c: [f64; 3],
        /// Major radius.
        big_r: f64,
        /// Minor radius.
        r: f64,
    },
}

fn place(k: usize, along: f64, a: f64, b: f64) -> [f64; 3] {
    let mut p = [0.0; 3];
    p[k] = along;
    p[(k + 1) % 3] = a;
    p[(k + 2) % 3] = b;
    p
}

/// Area of the disc (cx, cy, r) inside the rectangle [x0, x1] x [y0, y1], exact.
pub fn disc_rect_area(cx: f64, cy: f64, r: f64, rect: Rect) -> f64 {
    let [x0, x1, y0, y1] = rect;
    let (a, b) = ((x0 - cx).max(-r), (x1 - cx).min(r));
    if a >= b {
        return 0.0;
    }
    let (lo, hi) = (y0 - cy, y1 - cy);
    // antiderivative of sqrt(r^2 - x^2)
    let g = |x: f64| {
        let x = x.clamp(-r, r);
        0.5 * (x * (r * r - x * x).max(0.0).sqrt() + r * r * (x / r).clamp(-1.0, 1.0).asin())
    };
    let s = |x: f64| (r * r - x * x).max(0.0).sqrt();
    let mut cuts = vec![a, b];
    for y in [lo, hi] {
        if y.abs() < r {
            let w = (r * r - y * y).sqrt();
            for x in [-w, w] {
                if x > a && x < b {
                    cuts.push(x);
                }
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    let mut area = 0.0;
    for w in cuts.windows(2) {
        let (u, v) = (w[0], w[1]);
        if v <= u {
            continue;
        }
        let m = s(0.5 * (u + v));
        // top = min(hi, s), bottom = max(lo, -s); integrate top - bottom
        let top_const = hi < m;
        let bot_const = lo > -m;
        let top_mid = if top_const { hi } else { m };
        let bot_mid = if bot_const { lo } else { -m };
        if top_mid <= bot_mid {
            continue;
        }
        let int_top = if top_const { hi * (v - u) } else { g(v) - g(u) };
        let int_bot = if bot_const {
            lo * (v - u)
        } else {
            -(g(v) - g(u))
        };
        area += int_top - int_bot;
    }
    area.max(0.0)
}

impl Hole {
    fn contains(&self, a: f64, b: f64) -> bool {
        match *self {
            Hole::Circle(ca, cb, r) => (a - ca).powi(2) + (b - cb).powi(2) < r * r,
            Hole::Rect([a0, a1, b0, b1]) => a > a0 && a < a1 && b > b0 && b < b1,
        }
    }

    fn area_in(&self, rect: Rect) -> f64 {
        match *self {
            Hole::Circle(ca, cb, r) => disc_rect_area(ca, cb, r, rect),
            Hole::Rect([a0, a1, b0, b1]) => {
                let w = (a1.min(rect[1]) - a0.max(rect[0])).max(0.0);
                let h = (b1.min(rect[3]) - b0.max(rect[2])).max(0.0);
                w * h
            }
        }
    }
}

impl Patch {
    /// The whole parameter domain.
    pub fn domain(&self) -> Rect {
        match self {
            Patch::Plane { rect, .. } => *rect,
            Patch::Annulus { r0, r1, .. } => [*r0, *r1, 0.0, TAU],
            Patch::Cylinder { h, .. } => [0.0, TAU, h[0], h[1]],
            Patch::Sphere { .. } => [0.0, PI, 0.0, TAU],
            Patch::Torus { .. } => [0.0, TAU, 0.0, TAU],
        }
    }

    /// How many equal parts to split the domain's s and t ranges into so every
    /// cell spans at most about `delta` in space.
    pub fn splits(&self, delta: f64) -> (usize, usize) {
        let n = |len: f64| ((len / delta).ceil() as usize).max(1);
        match self {
            Patch::Plane { rect, .. } => (n(rect[1] - rect[0]), n(rect[3] - rect[2])),
            Patch::Annulus { r0, r1, .. } => (n(r1 - r0), n(TAU * r1)),
            Patch::Cylinder { r, h, .. } => (n(TAU * r), n(h[1] - h[0])),
            Patch::Sphere { r, .. } => (n(PI * r), n(TAU * r)),
            Patch::Torus { big_r, r, .. } => (n(TAU * r), n(TAU * (big_r + r))),
        }
    }

    /// Exact surface area of the cell `d` (a sub-rectangle of the domain).
    pub fn area(&self, d: Rect) -> f64 {
        let [s0, s1, t0, t1] = d;
        match self {
            Patch::Plane { holes, .. } => {
                let full = (s1 - s0) * (t1 - t0);
                let a = full - holes.iter().map(|h| h.area_in(d)).sum::<f64>();
                // slivers (mostly inside a hole) are dropped so rejection sampling stays fast
                if a < 1e-4 * full {
                    0.0
                } else {
                    a
                }
            }
            Patch::Annulus { .. } => 0.5 * (s1 * s1 - s0 * s0) * (t1 - t0),
            Patch::Cylinder { r, .. } => r * (s1 - s0) * (t1 - t0),
            Patch::Sphere { r, .. } => r * r * (s0.cos() - s1.cos()) * (t1 - t0),
            Patch::Torus { big_r, r, .. } => {
                r * (t1 - t0) * (big_r * (s1 - s0) + r * (s1.sin() - s0.sin()))
            }
        }
    }

    /// The point at parameters (s, t) (ignores holes).
    pub fn point(&self, s: f64, t: f64) -> [f64; 3] {
        self.eval(s, t).pos
    }

    fn eval(&self, s: f64, t: f64) -> Surf {
        match *self {
            Patch::Plane { k, at, sign, .. } => Surf {
                pos: place(k, at, s, t),
                normal: place(k, sign, 0.0, 0.0),
            },
            Patch::Annulus { k, at, sign, c, .. } => {
                let (sn, cs) = t.sin_cos();
                Surf {
                    pos: place(k, at, c[0] + s * cs, c[1] + s * sn),
                    normal: place(k, sign, 0.0, 0.0),
                }
            }
            Patch::Cylinder {
                k, c, r, outward, ..
            } => {
                let (sn, cs) = s.sin_cos();
                let o = if outward { 1.0 } else { -1.0 };
                Surf {
                    pos: place(k, t, c[0] + r * cs, c[1] + r * sn),
                    normal: place(k, 0.0, o * cs, o * sn),
                }
            }
            Patch::Sphere { c, r } => {
                let (sa, ca) = s.sin_cos();
                let (sp, cp) = t.sin_cos();
                let n = [sa * cp, sa * sp, ca];
                Surf {
                    pos: [c[0] + r * n[0], c[1] + r * n[1], c[2] + r * n[2]],
                    normal: n,
                }
            }
            Patch::Torus { k, c, big_r, r } => {
                let (st, ct) = s.sin_cos();
                let (sp, cp) = t.sin_cos();
                let rho = big_r + r * ct;
                let off = place(k, r * st, rho * cp, rho * sp);
                Surf {
                    pos: [c[0] + off[0], c[1] + off[1], c[2] + off[2]],
                    normal: place(k, st, ct * cp, ct * sp),
                }
            }
        }
    }

    /// A point uniform in surface area over the cell `d` (which must have a
    /// positive [`Patch::area`]).
    pub fn sample(&self, d: Rect, rng: &mut Rng) -> Surf {
        let [s0, s1, t0, t1] = d;
        match self {
            Patch::Plane { holes, .. } => {
                // rejection against the holes; cells with area > 1e-4 of their
                // rectangle accept at least that often
                let mut a = rng.range(s0, s1);
                let mut b = rng.range(t0, t1);
                for _ in 0..10_000_000 {
                    if !holes.iter().any(|h| h.contains(a, b)) {
                        break;
                    }
                    a = rng.range(s0, s1);
                    b = rng.range(t0, t1);
                }
                self.eval(a, b)
            }
            Patch::Annulus { .. } => {
                let rho = rng.range(s0 * s0, s1 * s1).sqrt();
                self.eval(rho, rng.range(t0, t1))
            }
            Patch::Cylinder { .. } => self.eval(rng.range(s0, s1), rng.range(t0, t1)),
            Patch::Sphere { c, r } => {
                // Archimedes: uniform in cos(polar) is uniform in area
                let ca = rng.range(s1.cos(), s0.cos()).clamp(-1.0, 1.0);
                let sa = (1.0 - ca * ca).sqrt();
                let (sp, cp) = rng.range(t0, t1).sin_cos();
                let n = [sa * cp, sa * sp, ca];
                Surf {
                    pos: [c[0] + r * n[0], c[1] + r * n[1], c[2] + r * n[2]],
                    normal: n,
                }
            }
            Patch::Torus { k, c, big_r, r } => {
                // density of the tube angle is proportional to big_r + r cos(s)
                let (mut st, mut ct) = rng.range(s0, s1).sin_cos();
                while rng.f64() * (big_r + r) > big_r + r * ct {
                    (st, ct) = rng.range(s0, s1).sin_cos();
                }
                let (sp, cp) = rng.range(t0, t1).sin_cos();
                let rho = big_r + r * ct;
                let off = place(*k, r * st, rho * cp, rho * sp);
                Surf {
                    pos: [c[0] + off[0], c[1] + off[1], c[2] + off[2]],
                    normal: place(*k, st, ct * cp, ct * sp),
                }
            }
        }
    }
}

/// A shape: its kind and its surface patches.
#[derive(Debug, Clone)]
pub struct Shape {
    /// Which shape.
    pub kind: ShapeKind,
    /// The surface pieces; together they cover the surface exactly once.
    pub patches: Vec<Patch>,
}

fn plane(k: usize, at: f64, sign: f64, rect: Rect, holes: Vec<Hole>) -> Patch {
    Patch::Plane {
        k,
        at,
        sign,
        rect,
        holes,
    }
}

/// The six faces of the box [lo, hi] (no holes). Face coordinates follow
/// `place`: for k = 0 (a, b) = (y, z); k = 1 (z, x); k = 2 (x, y).
fn box_faces(lo: [f64; 3], hi: [f64; 3]) -> Vec<Patch> {
    let mut v = Vec::new();
    for k in 0..3 {
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let rect = [lo[a], hi[a], lo[b], hi[b]];
        v.push(plane(k, lo[k], -1.0, rect, vec![]));
        v.push(plane(k, hi[k], 1.0, rect, vec![]));
    }
    v
}

/// A post (closed capped cylinder along z).
fn post(cx: f64, cy: f64, r: f64, z0: f64, z1: f64) -> Vec<Patch> {
    let cap = |at: f64, sign: f64| Patch::Annulus {
        k: 2,
        at,
        sign,
        c: [cx, cy],
        r0: 0.0,
        r1: r,
    };
    vec![
        Patch::Cylinder {
            k: 2,
            c: [cx, cy],
            r,
            h: [z0, z1],
            outward: true,
        },
        cap(z0, -1.0),
        cap(z1, 1.0),
    ]
}

impl Shape {
    /// Builds the patches of `kind`.
    pub fn new(kind: ShapeKind) -> Shape {
        let patches = match kind {
            ShapeKind::PlateHoles => {
                let (lo, hi) = kind.bbox();
                let holes: Vec<Hole> = PLATE_HOLES
                    .iter()
                    .map(|h| Hole::Circle(h[0], h[1], PLATE_HOLE_R))
                    .collect();
                let mut v = box_faces(lo, hi);
                for f in v.iter_mut() {
                    if let Patch::Plane {
                        k: 2, holes: hs, ..
                    } = f
                    {
                        *hs = holes.clone();
                    }
                }
                for h in PLATE_HOLES {
                    v.push(Patch::Cylinder {
                        k: 2,
                        c: h,
                        r: PLATE_HOLE_R,
                        h: [lo[2], hi[2]],
                        outward: false,
                    });
                }
                v
            }
            ShapeKind::Tube => {
                let (ro, ri, h) = TUBE;
                let ring = |at: f64, sign: f64| Patch::Annulus {
                    k: 2,
                    at,
                    sign,
                    c: [0.0, 0.0],
                    r0: ri,
                    r1: ro,
                };
                let wall = |r: f64, outward: bool| Patch::Cylinder {
                    k: 2,
                    c: [0.0, 0.0],
                    r,
                    h: [0.0, h],
                    outward,
                };
                vec![
                    wall(ro, true),
                    wall(ri, false),
                    ring(0.0, -1.0),
                    ring(h, 1.0),
                ]
            }
            ShapeKind::BoxPocket => {
                let (lo, hi) = BLOCK;
                let (plo, phi) = POCKET;
                let mut v = box_faces(lo, hi);
                for f in v.iter_mut() {
                    if let Patch::Plane {
                        k: 2, sign, holes, ..
                    } = f
                    {
                        if *sign > 0.0 {
                            holes.push(Hole::Rect([plo[0], phi[0], plo[1], phi[1]]));
                        }
                    }
                }
                // pocket walls (normals point into the pocket) and floor
                let yz = [plo[1], phi[1], plo[2], phi[2]];
                let zx = [plo[2], phi[2], plo[0], phi[0]];
                v.push(plane(0, plo[0], 1.0, yz, vec![]));
                v.push(plane(0, phi[0], -1.0, yz, vec![]));
                v.push(plane(1, plo[1], 1.0, zx, vec![]));
                v.push(plane(1, phi[1], -1.0, zx, vec![]));
                v.push(plane(
                    2,
                    plo[2],
                    1.0,
                    [plo[0], phi[0], plo[1], phi[1]],
                    vec![],
                ));
                v
            }
            ShapeKind::LBracket => {
                let (blo, bhi) = L_BASE;
                let (llo, lhi) = L_LEG;
                let (hzx, hzy, hzr) = L_HOLE_Z;
                let (hxy, hxz, hxr) = L_HOLE_X;
                let zc = Hole::Circle(hzx, hzy, hzr);
                let xc = Hole::Circle(hxy, hxz, hxr);
                vec![
                    // bottom z = 0 and base top z = 15 (right of the leg)
                    plane(2, blo[2], -1.0, [blo[0], bhi[0], blo[1], bhi[1]], vec![zc]),
                    plane(2, bhi[2], 1.0, [lhi[0], bhi[0], blo[1], bhi[1]], vec![zc]),
                    // leg top z = 80
                    plane(2, lhi[2], 1.0, [llo[0], lhi[0], llo[1], lhi[1]], vec![]),
                    // x = -50 back face (y, z), x = -35 leg front above the base, x = 50 end
                    plane(0, llo[0], -1.0, [llo[1], lhi[1], llo[2], lhi[2]], vec![xc]),
                    plane(0, lhi[0], 1.0, [llo[1], lhi[1], bhi[2], lhi[2]], vec![xc]),
                    plane(0, bhi[0], 1.0, [blo[1], bhi[1], blo[2], bhi[2]], vec![]),
                    // y = -30 / +30 sides (z, x): base strip and leg strip above it
                    plane(1, blo[1], -1.0, [blo[2], bhi[2], blo[0], bhi[0]], vec![]),
                    plane(1, blo[1], -1.0, [bhi[2], lhi[2], llo[0], lhi[0]], vec![]),
                    plane(1, bhi[1], 1.0, [blo[2], bhi[2], blo[0], bhi[0]], vec![]),
                    plane(1, bhi[1], 1.0, [bhi[2], lhi[2], llo[0], lhi[0]], vec![]),
                    // hole walls
                    Patch::Cylinder {
                        k: 2,
                        c: [hzx, hzy],
                        r: hzr,
                        h: [blo[2], bhi[2]],
                        outward: false,
                    },
                    Patch::Cylinder {
                        k: 0,
                        c: [hxy, hxz],
                        r: hxr,
                        h: [llo[0], lhi[0]],
                        outward: false,
                    },
                ]
            }
            ShapeKind::Sphere => vec![Patch::Sphere {
                c: [0.0, 0.0, SPHERE_R],
                r: SPHERE_R,
            }],
            ShapeKind::Torus => {
                let (big_r, r) = TORUS;
                vec![Patch::Torus {
                    k: 1,
                    c: [0.0, 0.0, big_r + r],
                    big_r,
                    r,
                }]
            }
            ShapeKind::TwoPosts => POSTS
                .iter()
                .flat_map(|&(cx, r)| post(cx, 0.0, r, 0.0, POST_H))
                .collect(),
        };
        Shape { kind, patches }
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.patches.iter().map(|p| p.area(p.domain())).sum()
    }

    /// A sampler of patches with probability proportional to their area
    /// (one draw of the `Rng` per pick); the areas are computed once.
    pub fn patch_picker<'s>(&'s self) -> impl Fn(&mut Rng) -> &'s Patch + 's {
        let areas: Vec<f64> = self.patches.iter().map(|p| p.area(p.domain())).collect();
        let total: f64 = areas.iter().sum();
        move |rng| {
            let mut x = rng.f64() * total;
            let mut patch = &self.patches[0];
            for (p, &a) in self.patches.iter().zip(&areas) {
                patch = p;
                if x < a {
                    break;
                }
                x -= a;
            }
            patch
        }
    }
}

/// A one-paragraph description of each shape for `xsect-gen list`.
pub fn describe(kind: ShapeKind) -> &'static str {
    match kind {
        ShapeKind::PlateHoles => {
            "plate 100 x 80 x 20 (x -50..50, y -40..40, z 0..20) with 4 through holes r=6 along z \
             at (+-30, +-22). z-sections (0<z<20): 1 outer rectangle + 4 holes; x/y-sections: \
             rectangles, split by the holes where the plane crosses them"
        }
        ShapeKind::Tube => {
            "tube r_out=40, r_in=30, z 0..100, axis z. z-sections: annulus (outer + hole); \
             x/y-sections through the axis: 2 rectangles"
        }
        ShapeKind::BoxPocket => {
            "block 100 x 70 x 40 (x -50..50, y -35..35, z 0..40) with a 50 x 50 pocket \
             (x -40..10, y -25..25) open at the top, floor at z=15. z<15: 1 rectangle; \
             z>15: outer + 1 rectangular hole; x/y-sections through the pocket: U shape"
        }
        ShapeKind::LBracket => {
            "L-bracket: base x -50..50, z 0..15, leg x -50..-35, z 0..80, both y -30..30; \
             hole r=8 along z through the base at (15, 0), hole r=8 along x through the leg \
             at (y 0, z 50). z<15: rectangle + 1 hole; 15<z<80: leg rectangle, split in 2 \
             for 42<z<58"
        }
        ShapeKind::Sphere => "sphere r=50 centred at (0, 0, 50). Every section: 1 circle",
        ShapeKind::Torus => {
            "torus R=35, r=13, axis along y, centre (0, 0, 48). z-sections: 2 loops for \
             |z-48| < 22, 1 loop for 22 < |z-48| < 48; y-sections (|y|<13): annulus"
        }
        ShapeKind::TwoPosts => {
            "two posts along z, z 0..100: r=15 at x=-30 and r=12 at x=30 (y=0). \
             z-sections: 2 separate circles"
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::ALL_SHAPES;

    #[test]
    fn disc_rect_area_matches_closed_forms_and_sampling() {
        let r = 6.0;
        let full = PI * r * r;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.max(1.0);
        assert!(close(
            disc_rect_area(1.0, 2.0, r, [-10.0, 10.0, -10.0, 10.0]),
            full
        ));
        assert!(close(
            disc_rect_area(0.0, 0.0, r, [0.0, 10.0, -10.0, 10.0]),
            full / 2.0
        ));
        assert!(close(
            disc_rect_area(0.0, 0.0, r, [0.0, 10.0, 0.0, 10.0]),
            full / 4.0
        ));
        assert_eq!(disc_rect_area(0.0, 0.0, r, [7.0, 10.0, 0.0, 10.0]), 0.0);
        // circular segment: x > 3 holds r^2 acos(d/r) - d sqrt(r^2 - d^2)
        let d: f64 = 3.0;
        let seg = r * r * (d / r).acos() - d * (r * r - d * d).sqrt();
        assert!(close(
            disc_rect_area(0.0, 0.0, r, [3.0, 10.0, -10.0, 10.0]),
            seg
        ));
        // an arbitrary rectangle against a fine midpoint grid
        let rect = [-2.3, 4.1, -5.5, 1.7];
        let n = 2000;
        let (w, h) = (
            (rect[1] - rect[0]) / n as f64,
            (rect[3] - rect[2]) / n as f64,
        );
        let mut inside = 0u64;
        for i in 0..n {
            for j in 0..n {
                let x = rect[0] + (i as f64 + 0.5) * w;
                let y = rect[2] + (j as f64 + 0.5) * h;
                if (x - 0.5).powi(2) + (y + 1.0).powi(2) < r * r {
                    inside += 1;
                }
            }
        }
        let grid = inside as f64 * w * h;
        let exact = disc_rect_area(0.5, -1.0, r, rect);
        assert!((grid - exact).abs() < 1e-3 * exact, "{grid} vs {exact}");
    }

    #[test]
    fn areas_are_the_closed_forms() {
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b;
        let tube = 2.0 * PI * (40.0 + 30.0) * 100.0 + 2.0 * PI * (1600.0 - 900.0);
        assert!(close(Shape::new(ShapeKind::Tube).area(), tube));
        assert!(close(
            Shape::new(ShapeKind::Sphere).area(),
            4.0 * PI * 2500.0
        ));
        assert!(close(
            Shape::new(ShapeKind::Torus).area(),
            4.0 * PI * PI * 35.0 * 13.0
        ));
        let posts = 2.0 * PI * (15.0 + 12.0) * 100.0 + 2.0 * PI * (225.0 + 144.0);
        assert!(close(Shape::new(ShapeKind::TwoPosts).area(), posts));
        // box with pocket: block surface minus the pocket opening plus 4 walls and floor
        let block = 2.0 * (100.0 * 70.0 + 100.0 * 40.0 + 70.0 * 40.0);
        let pocket = -2500.0 + 4.0 * 50.0 * 25.0 + 2500.0;
        assert!(close(
            Shape::new(ShapeKind::BoxPocket).area(),
            block + pocket
        ));
    }

    #[test]
    fn cells_tile_every_patch_exactly() {
        for kind in ALL_SHAPES {
            let shape = Shape::new(kind);
            for p in &shape.patches {
                let d = p.domain();
                let (ns, nt) = p.splits(0.7);
                let mut sum = 0.0;
                for i in 0..ns {
                    for j in 0..nt {
                        let s0 = d[0] + (d[1] - d[0]) * i as f64 / ns as f64;
                        let s1 = d[0] + (d[1] - d[0]) * (i + 1) as f64 / ns as f64;
                        let t0 = d[2] + (d[3] - d[2]) * j as f64 / nt as f64;
                        let t1 = d[2] + (d[3] - d[2]) * (j + 1) as f64 / nt as f64;
                        sum += p.area([s0, s1, t0, t1]);
                    }
                }
                let whole = p.area(d);
                // only sliver cells (< 1e-4 of their rectangle, next to holes) are dropped
                assert!(
                    (sum - whole).abs() < 1e-4 * whole,
                    "{}: {sum} vs {whole}",
                    kind.name()
                );
            }
        }
    }

    #[test]
    fn samples_lie_on_the_surface_with_outward_normals() {
        let mut rng = Rng::new(1, 9);
        for kind in ALL_SHAPES {
            let shape = Shape::new(kind);
            for p in &shape.patches {
                let d = p.domain();
                for _ in 0..2000 {
                    let s = p.sample(d, &mut rng);
                    assert!(kind.sdf(s.pos).abs() < 1e-9, "{}: {:?}", kind.name(), s.pos);
                    let n = s.normal;
                    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                    assert!((len - 1.0).abs() < 1e-12);
                    // the normal points outward: a step along it leaves the solid
                    let out = [
                        s.pos[0] + 0.01 * n[0],
                        s.pos[1] + 0.01 * n[1],
                        s.pos[2] + 0.01 * n[2],
                    ];
                    assert!(
                        kind.sdf(out) > 0.0,
                        "{}: inward normal at {:?}",
                        kind.name(),
                        s.pos
                    );
                }
            }
        }
    }
}
