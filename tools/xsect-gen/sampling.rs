//! Point generation: surface sampling, noise, outliers and point order, in
//! constant memory (the cloud is never held; only a per-cell table whose size
//! depends on the shape and `--cell`, not on the point count).
//!
//! * `shuffled`: every point is independent: a patch chosen by area, a point
//!   uniform on it. Outliers are spread over the stream (exactly
//!   `round(outliers * points)` of them, each position in the stream equally likely).
//! * ordered modes split every patch into parameter cells of at most `--cell`
//!   units across, and the outlier box into slabs/tiles; each cell receives
//!   its share of the points by systematic allocation (exact total, every cell
//!   within one point of `points * cell_area / total_area`), and cells are
//!   emitted in the order's key. So every z-slab's points arrive within the
//!   stretch of the file covering its cells (`sorted-z`, `scanlines`, `tiles`
//!   are all z-major). Point `k` of an ordered stream uses its own RNG stream
//!   `(seed, k + 1)`, so `--permute` can emit the same points in the order of
//!   a pseudo-random bijection of `0..points` ([`Permutation`]).

use crate::rng::Rng;
use crate::shapes::{Patch, Rect, Shape, Surf};

/// The order points are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Order {
    /// Every point independently random.
    Shuffled,
    /// Horizontal scan lines (z bands of `--line` units) bottom to top; within a
    /// line by azimuth around the vertical axis, alternating direction.
    Scanlines,
    /// z layers of `--tile`-unit cubes, each layer row by row (y, then x).
    Tiles,
    /// Nondecreasing x (to within `--cell`).
    SortedX,
    /// Nondecreasing y (to within `--cell`).
    SortedY,
    /// Nondecreasing z (to within `--cell`).
    SortedZ,
}

/// What to generate.
#[derive(Debug, Clone)]
pub struct GenParams {
    /// Total point count (outliers included).
    pub points: u64,
    /// Gaussian noise sigma per axis, in model units.
    pub noise: f64,
    /// Fraction of the points that are outliers.
    pub outliers: f64,
    /// Point order.
    pub order: Order,
    /// Seed.
    pub seed: u64,
    /// Ordered modes: largest cell size in model units.
    pub cell: f64,
    /// `tiles`: tile edge.
    pub tile: f64,
    /// `scanlines`: line spacing.
    pub line: f64,
    /// Translation added to every point (world coordinates).
    pub translate: [f64; 3],
    /// Ordered modes: write the same points in a pseudo-random order.
    pub permute: bool,
    /// Spherical regions of the surface left unsampled (occluders).
    pub gaps: Vec<Gap>,
}

/// A spherical hole in the sampling (model coordinates): surface points
/// inside it are never generated; the point count is kept by sampling the
/// rest of the surface.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Gap {
    /// Centre (on the surface).
    pub centre: [f64; 3],
    /// Radius.
    pub radius: f64,
}

impl Gap {
    fn contains(&self, p: [f64; 3]) -> bool {
        let d2: f64 = (0..3).map(|i| (p[i] - self.centre[i]).powi(2)).sum();
        d2 < self.radius * self.radius
    }
}

fn in_gaps(gaps: &[Gap], p: [f64; 3]) -> bool {
    gaps.iter().any(|g| g.contains(p))
}

/// `k` gaps of radius 4..10 centred on area-uniform surface points (seeded).
pub fn make_gaps(shape: &Shape, k: usize, seed: u64) -> Vec<Gap> {
    let mut rng = Rng::new(seed, u64::MAX);
    let pick = shape.patch_picker();
    (0..k)
        .map(|_| {
            let patch = pick(&mut rng);
            let centre = patch.sample(patch.domain(), &mut rng).pos;
            Gap {
                centre,
                radius: rng.range(4.0, 10.0),
            }
        })
        .collect()
}

/// Fraction of the surface outside the gaps (Monte Carlo, 200 k samples).
pub fn uncovered_fraction(shape: &Shape, gaps: &[Gap], seed: u64) -> f64 {
    if gaps.is_empty() {
        return 1.0;
    }
    let mut rng = Rng::new(seed, u64::MAX - 1);
    let n = 200_000;
    let mut outside = 0usize;
    let pick = shape.patch_picker();
    for _ in 0..n {
        let patch = pick(&mut rng);
        if !in_gaps(gaps, patch.sample(patch.domain(), &mut rng).pos) {
            outside += 1;
        }
    }
    outside as f64 / n as f64
}

/// Samples `rect` of `patch` outside the gaps (rejection; a cell is only used
/// when some of it is uncovered, so this ends; capped as a safety net).
fn sample_outside(patch: &Patch, rect: Rect, gaps: &[Gap], rng: &mut Rng) -> Surf {
    let mut s = patch.sample(rect, rng);
    for _ in 0..1_000_000 {
        if !in_gaps(gaps, s.pos) {
            break;
        }
        s = patch.sample(rect, rng);
    }
    s
}

/// One generated point.
#[derive(Debug, Clone, Copy, Default)]
pub struct GenPoint {
    /// Position (world coordinates).
    pub pos: [f64; 3],
    /// Surface normal at the sampled surface point (0 for outliers).
    pub normal: [f32; 3],
    /// Index of the patch it came from (`u16::MAX` for outliers).
    pub patch: u16,
}

impl GenPoint {
    /// True for an outlier.
    pub fn is_outlier(&self) -> bool {
        self.patch == u16::MAX
    }
}

/// The box outliers are drawn from: the shape's bbox grown by 10 % per side.
pub fn outlier_box(shape: &Shape) -> ([f64; 3], [f64; 3]) {
    let (mut lo, mut hi) = shape.kind.bbox();
    for i in 0..3 {
        let g = 0.1 * (hi[i] - lo[i]);
        lo[i] -= g;
        hi[i] += g;
    }
    (lo, hi)
}

#[derive(Debug, Clone, Copy)]
enum CellKind {
    Surface(u16),
    Volume,
}

#[derive(Debug, Clone, Copy)]
struct Cell {
    kind: CellKind,
    /// Parameter rectangle (surface) or [x0, x1, y0, y1] (volume, with z below).
    rect: Rect,
    z: [f64; 2],
    weight: f64,
    key: [f64; 3],
    count: u64,
}

enum Mode {
    Shuffled {
        patch_cdf: Vec<f64>,
        outliers_left: u64,
    },
    Ordered {
        cells: Vec<Cell>,
        /// Stream index of each cell's first point.
        starts: Vec<u64>,
        next: usize,
        left_in_cell: u64,
        permutation: Option<Permutation>,
    },
}

/// Streams the points of one cloud.
pub struct Generator {
    shape: Shape,
    params: GenParams,
    rng: Rng,
    emitted: u64,
    obox: ([f64; 3], [f64; 3]),
    mode: Mode,
}

fn order_key(order: Order, p: [f64; 3], centre: [f64; 2], line: f64, tile: f64) -> [f64; 3] {
    match order {
        Order::Shuffled => [0.0; 3],
        Order::SortedX => [p[0], 0.0, 0.0],
        Order::SortedY => [p[1], 0.0, 0.0],
        Order::SortedZ => [p[2], 0.0, 0.0],
        Order::Scanlines => {
            let band = (p[2] / line).floor();
            let mut ang = (p[1] - centre[1]).atan2(p[0] - centre[0]);
            if band.rem_euclid(2.0) == 1.0 {
                ang = -ang;
            }
            [band, ang, 0.0]
        }
        Order::Tiles => {
            let t = |v: f64| (v / tile).floor();
            let (ix, iy, iz) = (t(p[0]), t(p[1]), t(p[2]));
            // boustrophedon rows so consecutive tiles touch
            let ix = if iy.rem_euclid(2.0) == 1.0 { -ix } else { ix };
            [iz, iy, ix]
        }
    }
}

/// Systematic allocation of `n` points over `cells` by weight (exact total).
fn allocate(cells: &mut [&mut Cell], n: u64, u: f64) {
    let total: f64 = cells.iter().map(|c| c.weight).sum();
    if total <= 0.0 || cells.is_empty() {
        return;
    }
    let mut cum = 0.0;
    let mut prev = 0u64;
    let nf = n as f64;
    let last = cells.len() - 1;
    for (i, c) in cells.iter_mut().enumerate() {
        cum += c.weight;
        let edge = if i == last {
            n
        } else {
            ((nf * (cum / total) + u).floor() as u64).min(n)
        };
        c.count = edge.saturating_sub(prev);
        prev = prev.max(edge);
    }
}

impl Generator {
    /// Prepares the generator (builds the cell table for ordered modes);
    /// refuses cell tables above [`MAX_CELLS`].
    pub fn new(shape: Shape, params: GenParams) -> xsect::Result<Generator> {
        let cells = cell_estimate(&shape, &params);
        if cells > MAX_CELLS {
            return Err(xsect::Error::usage(
                format!(
                    "--order {:?} with --cell {} / --tile {} / --line {} needs {:.0} cells \
                     (~{:.0} MB), more than the limit of {MAX_CELLS:.0}",
                    params.order,
                    params.cell,
                    params.tile,
                    params.line,
                    cells,
                    cells * 100.0 / 1e6
                ),
                "use a larger --cell (default 0.5) or --tile (default 10)",
            ));
        }
        let mut rng = Rng::new(params.seed, 0);
        let obox = outlier_box(&shape);
        let n_out = ((params.outliers * params.points as f64).round() as u64).min(params.points);
        let mode = if params.order == Order::Shuffled {
            let mut cdf = Vec::new();
            let mut acc = 0.0;
            for p in &shape.patches {
                acc += p.area(p.domain());
                cdf.push(acc);
            }
            Mode::Shuffled {
                patch_cdf: cdf,
                outliers_left: n_out,
            }
        } else {
            let cells = build_cells(&shape, &params, obox, n_out, &mut rng);
            let mut starts = Vec::with_capacity(cells.len());
            let mut acc = 0u64;
            for c in &cells {
                starts.push(acc);
                acc += c.count;
            }
            Mode::Ordered {
                cells,
                starts,
                next: 0,
                left_in_cell: 0,
                permutation: params
                    .permute
                    .then(|| Permutation::new(params.points, params.seed)),
            }
        };
        Ok(Generator {
            shape,
            params,
            rng,
            emitted: 0,
            obox,
            mode,
        })
    }

    /// Points still to come.
    pub fn remaining(&self) -> u64 {
        self.params.points - self.emitted
    }

    /// Number of cells in the order table (0 for shuffled).
    pub fn cell_count(&self) -> usize {
        match &self.mode {
            Mode::Shuffled { .. } => 0,
            Mode::Ordered { cells, .. } => cells.len(),
        }
    }

    fn finish_point(
        params: &GenParams,
        rng: &mut Rng,
        s: crate::shapes::Surf,
        patch: u16,
    ) -> GenPoint {
        let sigma = params.noise;
        let t = params.translate;
        let mut pos = s.pos;
        if sigma > 0.0 {
            for v in pos.iter_mut() {
                *v += sigma * rng.normal();
            }
        }
        GenPoint {
            pos: [pos[0] + t[0], pos[1] + t[1], pos[2] + t[2]],
            normal: [s.normal[0] as f32, s.normal[1] as f32, s.normal[2] as f32],
            patch,
        }
    }

    fn outlier(params: &GenParams, rng: &mut Rng, lo: [f64; 3], hi: [f64; 3]) -> GenPoint {
        let t = params.translate;
        let mut pos = [0.0; 3];
        for i in 0..3 {
            pos[i] = rng.range(lo[i], hi[i]) + t[i];
        }
        GenPoint {
            pos,
            normal: [0.0; 3],
            patch: u16::MAX,
        }
    }

    /// Appends up to `max` points to `out`; returns how many (0 when done).
    pub fn fill(&mut self, out: &mut Vec<GenPoint>, max: usize) -> usize {
        let n = (self.remaining().min(max as u64)) as usize;
        if matches!(
            self.mode,
            Mode::Ordered {
                permutation: Some(_),
                ..
            }
        ) {
            return self.fill_permuted(out, n);
        }
        for _ in 0..n {
            let p = self.next_point();
            self.emitted += 1;
            out.push(p);
        }
        n
    }

    /// Permuted output: the batch's ordered indices are sorted so cells are
    /// visited in order (cache-friendly), then points go back to their slots.
    fn fill_permuted(&mut self, out: &mut Vec<GenPoint>, n: usize) -> usize {
        let Mode::Ordered {
            cells,
            starts,
            permutation: Some(p),
            ..
        } = &self.mode
        else {
            return 0;
        };
        let mut idx: Vec<(u64, u32)> = (0..n)
            .map(|j| (p.apply(self.emitted + j as u64), j as u32))
            .collect();
        idx.sort_unstable();
        let base = out.len();
        out.resize(base + n, GenPoint::default());
        let mut ci = 0usize;
        for (k, slot) in idx {
            ci += starts[ci..].partition_point(|&s| s <= k) - 1;
            out[base + slot as usize] = self.point_in(cells[ci], k);
        }
        self.emitted += n as u64;
        n
    }

    /// Point `k` of the ordered stream, which falls in cell `c`.
    fn point_in(&self, c: Cell, k: u64) -> GenPoint {
        let mut rng = Rng::new(self.params.seed, k.wrapping_add(1));
        match c.kind {
            CellKind::Surface(i) => {
                let patch = &self.shape.patches[i as usize];
                let s = if self.params.gaps.is_empty() {
                    patch.sample(c.rect, &mut rng)
                } else {
                    sample_outside(patch, c.rect, &self.params.gaps, &mut rng)
                };
                Self::finish_point(&self.params, &mut rng, s, i)
            }
            CellKind::Volume => Self::outlier(
                &self.params,
                &mut rng,
                [c.rect[0], c.rect[2], c.z[0]],
                [c.rect[1], c.rect[3], c.z[1]],
            ),
        }
    }

    fn next_point(&mut self) -> GenPoint {
        let remaining = self.remaining();
        match &mut self.mode {
            Mode::Shuffled {
                patch_cdf,
                outliers_left,
            } => {
                // exactly `outliers_left` of the `remaining` points are outliers
                if *outliers_left > 0 && (self.rng.next_u64() % remaining) < *outliers_left {
                    *outliers_left -= 1;
                    let (lo, hi) = self.obox;
                    return Self::outlier(&self.params, &mut self.rng, lo, hi);
                }
                let total = patch_cdf.last().copied().unwrap_or(0.0);
                // with gaps, redraw patch and point until outside them: uniform
                // on the uncovered surface (main checks that >= 5 % is uncovered)
                loop {
                    let x = self.rng.f64() * total;
                    let i = patch_cdf
                        .partition_point(|&c| c <= x)
                        .min(patch_cdf.len() - 1);
                    let patch = &self.shape.patches[i];
                    let s = patch.sample(patch.domain(), &mut self.rng);
                    if self.params.gaps.is_empty() || !in_gaps(&self.params.gaps, s.pos) {
                        return Self::finish_point(&self.params, &mut self.rng, s, i as u16);
                    }
                }
            }
            Mode::Ordered {
                cells,
                next,
                left_in_cell,
                ..
            } => {
                // point k of the ordered stream is a pure function of (seed, k),
                // so a permuted stream (see `fill_permuted`) holds the same points
                let k = self.emitted;
                while *left_in_cell == 0 {
                    *left_in_cell = cells[*next].count;
                    *next += 1;
                }
                *left_in_cell -= 1;
                let c = cells[*next - 1];
                self.point_in(c, k)
            }
        }
    }
}

/// A pseudo-random bijection of `0..n`: a 4-round Feistel network on the
/// smallest even-bit-width domain holding `n`, with cycle walking.
#[derive(Debug, Clone)]
pub struct Permutation {
    n: u64,
    half_bits: u32,
    keys: [u64; 4],
}

impl Permutation {
    /// The permutation of `0..n` for `seed`.
    pub fn new(n: u64, seed: u64) -> Permutation {
        let bits = 64 - n.max(2).saturating_sub(1).leading_zeros();
        let half_bits = bits.div_ceil(2).max(1);
        let mut sm = seed ^ 0x005E_ED0F_9E2A_7B3C;
        let keys = [
            crate::rng::splitmix64(&mut sm),
            crate::rng::splitmix64(&mut sm),
            crate::rng::splitmix64(&mut sm),
            crate::rng::splitmix64(&mut sm),
        ];
        Permutation { n, half_bits, keys }
    }

    fn round(&self, x: u64) -> u64 {
        let mask = (1u64 << self.half_bits) - 1;
        let (mut l, mut r) = (x >> self.half_bits, x & mask);
        for key in self.keys {
            let mut h = r ^ key;
            let f = crate::rng::splitmix64(&mut h) & mask;
            (l, r) = (r, l ^ f);
        }
        (l << self.half_bits) | r
    }

    /// The image of `k` (`k < n`).
    pub fn apply(&self, k: u64) -> u64 {
        let mut x = self.round(k);
        while x >= self.n {
            x = self.round(x);
        }
        x
    }
}

/// The share of a cell outside the gaps: 1 when no gap comes near it, else
/// estimated from 64 deterministic samples of the cell (density near gap
/// edges is therefore uniform only to within that estimate).
fn uncovered_share(patch: &Patch, rect: Rect, mid: [f64; 3], gaps: &[Gap], id: usize) -> f64 {
    let [s0, s1, t0, t1] = rect;
    let reach = [
        patch.point(s0, t0),
        patch.point(s1, t0),
        patch.point(s0, t1),
        patch.point(s1, t1),
    ]
    .iter()
    .map(|c| (0..3).map(|i| (c[i] - mid[i]).powi(2)).sum::<f64>().sqrt())
    .fold(0.0, f64::max);
    let near = gaps.iter().any(|g| {
        let d2: f64 = (0..3).map(|i| (mid[i] - g.centre[i]).powi(2)).sum();
        d2.sqrt() < g.radius + reach + 1e-9
    });
    if !near {
        return 1.0;
    }
    let mut rng = Rng::new(0x9A95, id as u64);
    let n = 64;
    let outside = (0..n)
        .filter(|_| !in_gaps(gaps, patch.sample(rect, &mut rng).pos))
        .count();
    outside as f64 / n as f64
}

/// How the outlier box is split into volume cells for an order.
fn volume_splits(params: &GenParams, obox: ([f64; 3], [f64; 3])) -> [usize; 3] {
    let (lo, hi) = obox;
    let n = |i: usize, step: f64| (((hi[i] - lo[i]) / step).ceil() as usize).max(1);
    match params.order {
        Order::Shuffled => [1, 1, 1],
        Order::SortedX => [n(0, params.cell), 1, 1],
        Order::SortedY => [1, n(1, params.cell), 1],
        Order::SortedZ => [1, 1, n(2, params.cell)],
        Order::Scanlines => [1, 1, n(2, params.line)],
        Order::Tiles => [n(0, params.tile), n(1, params.tile), n(2, params.tile)],
    }
}

/// Most cells an ordered cloud may use (about 100 bytes each while the table
/// is built).
pub const MAX_CELLS: f64 = 5e6;

/// The number of cells the order table would have (before empty cells are dropped).
pub fn cell_estimate(shape: &Shape, params: &GenParams) -> f64 {
    if params.order == Order::Shuffled {
        return 0.0;
    }
    let surface: f64 = shape
        .patches
        .iter()
        .map(|p| {
            let (a, b) = p.splits(params.cell);
            a as f64 * b as f64
        })
        .sum();
    let v = volume_splits(params, outlier_box(shape));
    surface + v.iter().map(|&k| k as f64).product::<f64>()
}

fn build_cells(
    shape: &Shape,
    params: &GenParams,
    obox: ([f64; 3], [f64; 3]),
    n_out: u64,
    rng: &mut Rng,
) -> Vec<Cell> {
    let (blo, bhi) = shape.kind.bbox();
    let centre = [0.5 * (blo[0] + bhi[0]), 0.5 * (blo[1] + bhi[1])];
    let key = |p: [f64; 3]| order_key(params.order, p, centre, params.line, params.tile);
    let mut cells = Vec::new();
    for (pi, patch) in shape.patches.iter().enumerate() {
        let (ns, nt) = patch.splits(params.cell);
        let d = patch.domain();
        let (ds, dt) = ((d[1] - d[0]) / ns as f64, (d[3] - d[2]) / nt as f64);
        for i in 0..ns {
            let s0 = d[0] + ds * i as f64;
            let s1 = if i + 1 == ns { d[1] } else { s0 + ds };
            for j in 0..nt {
                let t0 = d[2] + dt * j as f64;
                let t1 = if j + 1 == nt { d[3] } else { t0 + dt };
                let rect = [s0, s1, t0, t1];
                let mut weight = patch.area(rect);
                if weight <= 0.0 {
                    continue;
                }
                let mid = patch.point(0.5 * (s0 + s1), 0.5 * (t0 + t1));
                if !params.gaps.is_empty() {
                    weight *= uncovered_share(patch, rect, mid, &params.gaps, cells.len());
                    if weight <= 0.0 {
                        continue;
                    }
                }
                cells.push(Cell {
                    kind: CellKind::Surface(pi as u16),
                    rect,
                    z: [0.0; 2],
                    weight,
                    key: key(mid),
                    count: 0,
                });
            }
        }
    }
    // outlier volume cells: thin along the order's leading axis
    let (lo, hi) = obox;
    let size = |i: usize| hi[i] - lo[i];
    let splits = volume_splits(params, obox);
    let edges = |i: usize, k: usize| {
        let n = splits[i].max(1);
        (
            lo[i] + size(i) * k as f64 / n as f64,
            lo[i] + size(i) * (k + 1) as f64 / n as f64,
        )
    };
    for kz in 0..splits[2].max(1) {
        for ky in 0..splits[1].max(1) {
            for kx in 0..splits[0].max(1) {
                let (x0, x1) = edges(0, kx);
                let (y0, y1) = edges(1, ky);
                let (z0, z1) = edges(2, kz);
                let mut k = key([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)]);
                if params.order == Order::Scanlines {
                    k[1] = f64::NEG_INFINITY; // outliers open each line
                }
                cells.push(Cell {
                    kind: CellKind::Volume,
                    rect: [x0, x1, y0, y1],
                    z: [z0, z1],
                    weight: (x1 - x0) * (y1 - y0) * (z1 - z0),
                    key: k,
                    count: 0,
                });
            }
        }
    }
    cells.sort_by(|a, b| {
        a.key[0]
            .total_cmp(&b.key[0])
            .then(a.key[1].total_cmp(&b.key[1]))
            .then(a.key[2].total_cmp(&b.key[2]))
    });
    let n_surf = params.points - n_out;
    let u1 = rng.f64();
    let u2 = rng.f64();
    {
        let (mut surf, mut vol): (Vec<&mut Cell>, Vec<&mut Cell>) = cells
            .iter_mut()
            .partition(|c| matches!(c.kind, CellKind::Surface(_)));
        allocate(&mut surf, n_surf, u1);
        allocate(&mut vol, n_out, u2);
    }
    // drop empty cells so the table stays small to walk
    cells.retain(|c| c.count > 0);
    cells
}
