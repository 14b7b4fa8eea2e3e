//! The shapes' geometry as signed distance functions (negative inside).
//!
//! This file depends on `std` only, so integration tests can include it with
//! `#[path]` and check generated clouds against the exact surfaces. The sign
//! is exact everywhere; the magnitude is the exact Euclidean distance except
//! near concave CSG edges, where it is a lower bound.
//!
//! All shapes are about 100 units across, sit on z = 0 and are centred on
//! x = y = 0.

/// The shapes the generator knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// 100 x 80 x 20 plate with 4 through holes r = 6 along z.
    PlateHoles,
    /// Tube r_out = 40, r_in = 30, height 100.
    Tube,
    /// 100 x 70 x 40 block with a 50 x 50 pocket from z = 15 up.
    BoxPocket,
    /// L profile extruded along y, with a hole along z and one along x.
    LBracket,
    /// Sphere r = 50 centred at z = 50.
    Sphere,
    /// Torus R = 35, r = 13, axis along y, standing on z = 0.
    Torus,
    /// Two disjoint posts r = 15 and r = 12, height 100.
    TwoPosts,
}

/// Every shape, in the order `xsect-gen list` prints them.
pub const ALL_SHAPES: [ShapeKind; 7] = [
    ShapeKind::PlateHoles,
    ShapeKind::Tube,
    ShapeKind::BoxPocket,
    ShapeKind::LBracket,
    ShapeKind::Sphere,
    ShapeKind::Torus,
    ShapeKind::TwoPosts,
];

/// Plate: half sizes and hole centres.
pub const PLATE_HOLES: [[f64; 2]; 4] = [[-30.0, -22.0], [-30.0, 22.0], [30.0, -22.0], [30.0, 22.0]];
/// Plate hole radius.
pub const PLATE_HOLE_R: f64 = 6.0;
/// Tube radii and height.
pub const TUBE: (f64, f64, f64) = (40.0, 30.0, 100.0);
/// Box-with-pocket: block and pocket boxes (min, max).
pub const BLOCK: ([f64; 3], [f64; 3]) = ([-50.0, -35.0, 0.0], [50.0, 35.0, 40.0]);
/// The pocket (open at the top face z = 40).
pub const POCKET: ([f64; 3], [f64; 3]) = ([-40.0, -25.0, 15.0], [10.0, 25.0, 40.0]);
/// L-bracket base box.
pub const L_BASE: ([f64; 3], [f64; 3]) = ([-50.0, -30.0, 0.0], [50.0, 30.0, 15.0]);
/// L-bracket leg box.
pub const L_LEG: ([f64; 3], [f64; 3]) = ([-50.0, -30.0, 0.0], [-35.0, 30.0, 80.0]);
/// L-bracket hole along z through the base: centre (x, y) and radius.
pub const L_HOLE_Z: (f64, f64, f64) = (15.0, 0.0, 8.0);
/// L-bracket hole along x through the leg: centre (y, z) and radius.
pub const L_HOLE_X: (f64, f64, f64) = (0.0, 50.0, 8.0);
/// Sphere radius (centre at (0, 0, radius)).
pub const SPHERE_R: f64 = 50.0;
/// Torus major and minor radius (axis along y, centre at z = R + r).
pub const TORUS: (f64, f64) = (35.0, 13.0);
/// Posts: (x centre, radius); both at y = 0, height 100.
pub const POSTS: [(f64, f64); 2] = [(-30.0, 15.0), (30.0, 12.0)];
/// Post height.
pub const POST_H: f64 = 100.0;

impl ShapeKind {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::PlateHoles => "plate_holes",
            ShapeKind::Tube => "tube",
            ShapeKind::BoxPocket => "box_pocket",
            ShapeKind::LBracket => "l_bracket",
            ShapeKind::Sphere => "sphere",
            ShapeKind::Torus => "torus",
            ShapeKind::TwoPosts => "two_posts",
        }
    }

    /// Looks a shape up by name (a few aliases accepted).
    pub fn from_name(name: &str) -> Option<ShapeKind> {
        let n = name.to_ascii_lowercase().replace('-', "_");
        ALL_SHAPES
            .iter()
            .copied()
            .find(|s| s.name() == n)
            .or(match n.as_str() {
                "plate" => Some(ShapeKind::PlateHoles),
                "pipe" => Some(ShapeKind::Tube),
                "pocket_block" | "pocket" => Some(ShapeKind::BoxPocket),
                "l" | "bracket" => Some(ShapeKind::LBracket),
                "posts" => Some(ShapeKind::TwoPosts),
                _ => None,
            })
    }

    /// The shape's exact axis-aligned bounding box (min, max).
    pub fn bbox(self) -> ([f64; 3], [f64; 3]) {
        match self {
            ShapeKind::PlateHoles => ([-50.0, -40.0, 0.0], [50.0, 40.0, 20.0]),
            ShapeKind::Tube => ([-TUBE.0, -TUBE.0, 0.0], [TUBE.0, TUBE.0, TUBE.2]),
            ShapeKind::BoxPocket => BLOCK,
            ShapeKind::LBracket => (L_BASE.0, [L_BASE.1[0], L_BASE.1[1], L_LEG.1[2]]),
            ShapeKind::Sphere => (
                [-SPHERE_R, -SPHERE_R, 0.0],
                [SPHERE_R, SPHERE_R, 2.0 * SPHERE_R],
            ),
            ShapeKind::Torus => {
                let (r_big, r) = TORUS;
                ([-(r_big + r), -r, 0.0], [r_big + r, r, 2.0 * (r_big + r)])
            }
            ShapeKind::TwoPosts => (
                [POSTS[0].0 - POSTS[0].1, -POSTS[0].1, 0.0],
                [POSTS[1].0 + POSTS[1].1, POSTS[0].1, POST_H],
            ),
        }
    }

    /// Signed distance from `p` to the shape's surface (negative inside).
    pub fn sdf(self, p: [f64; 3]) -> f64 {
        let [x, y, z] = p;
        match self {
            ShapeKind::PlateHoles => {
                let (lo, hi) = self.bbox();
                let mut d = sd_box(p, lo, hi);
                for h in PLATE_HOLES {
                    d = d.max(PLATE_HOLE_R - (x - h[0]).hypot(y - h[1]));
                }
                d
            }
            ShapeKind::Tube => {
                let (ro, ri, h) = TUBE;
                sd_cyl_z(p, 0.0, 0.0, ro, 0.0, h).max(ri - x.hypot(y))
            }
            ShapeKind::BoxPocket => {
                let (plo, phi) = POCKET;
                // the pocket extends above the block so its top is open
                let pocket = sd_box(p, plo, [phi[0], phi[1], phi[2] + 20.0]);
                sd_box(p, BLOCK.0, BLOCK.1).max(-pocket)
            }
            ShapeKind::LBracket => {
                let body = sd_box(p, L_BASE.0, L_BASE.1).min(sd_box(p, L_LEG.0, L_LEG.1));
                let hz = L_HOLE_Z.2 - (x - L_HOLE_Z.0).hypot(y - L_HOLE_Z.1);
                let hx = L_HOLE_X.2 - (y - L_HOLE_X.0).hypot(z - L_HOLE_X.1);
                body.max(hz).max(hx)
            }
            ShapeKind::Sphere => (x * x + y * y + (z - SPHERE_R).powi(2)).sqrt() - SPHERE_R,
            ShapeKind::Torus => {
                let (r_big, r) = TORUS;
                let zc = r_big + r;
                let q = x.hypot(z - zc) - r_big;
                q.hypot(y) - r
            }
            ShapeKind::TwoPosts => POSTS
                .iter()
                .map(|&(cx, r)| sd_cyl_z(p, cx, 0.0, r, 0.0, POST_H))
                .fold(f64::INFINITY, f64::min),
        }
    }
}

/// Exact signed distance to the box [lo, hi].
pub fn sd_box(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let mut outside = 0.0f64;
    let mut inside = f64::NEG_INFINITY;
    for i in 0..3 {
        let c = 0.5 * (lo[i] + hi[i]);
        let h = 0.5 * (hi[i] - lo[i]);
        let q = (p[i] - c).abs() - h;
        outside += q.max(0.0).powi(2);
        inside = inside.max(q);
    }
    outside.sqrt() + inside.min(0.0)
}

/// Exact signed distance to a capped cylinder along z.
pub fn sd_cyl_z(p: [f64; 3], cx: f64, cy: f64, r: f64, z0: f64, z1: f64) -> f64 {
    let dr = (p[0] - cx).hypot(p[1] - cy) - r;
    let dz = (z0 - p[2]).max(p[2] - z1);
    dr.max(0.0).hypot(dz.max(0.0)) + dr.max(dz).min(0.0)
}
