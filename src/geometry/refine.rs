//! From a rim walk to the final feature points: centring in the noisy band,
//! corner recovery and simplification.
//!
//! The rim walk runs through the *outermost* samples, which lie about one
//! noise σ outside the true wall. Each step here is one function:
//!
//! 1. [`resample`] the walk at spacing `ε/4`;
//! 2. [`centre`]: move every sample along its normal to the outermost
//!    density peak ([`density_peak`]) of the normal offsets of the input
//!    points within `ε/2` (the middle of the band, or the wall band at the
//!    edge of a filled face; with heights, [`wall_at_mid_plane`] where an
//!    inclined wall explains the window better). This is
//!    repeated; **termination rule**: stop after the pass in which no sample
//!    moved more than `ε/100`, or after `CENTRE_PASSES` passes (on real
//!    slabs some sample always moves more, so all passes run); within a
//!    pass, a sample is done (not centred again) once neither it nor any
//!    sample of its tangent stencil moved that much in the last pass, since
//!    its window and normal are then those of the last pass (on the
//!    5M-point flange this skips 23 % of the windows: 77 k of 332 k). The first
//!    pass climbs from the outer edge of each window; later passes start at
//!    the peak the last one found (where the sample now is), so they cost
//!    about two kernel evaluations per window point. The first pass centres
//!    every other sample only (windows of radius `ε/2` every `ε/4` overlap
//!    four-fold); the ones between move by the mean of their neighbours'
//!    moves, and the later passes centre all. With heights, the
//!    inclined-wall fit runs on every window of the first pass, later only
//!    where the band leans across the slab or the inclined model came close
//!    to being taken ([`LEAN_FLAT`], [`GAIN_FLAT`]);
//! 3. [`find_corners`]: a sample is a corner when the turn over `±ε` is at
//!    least `corner_angle` and the turn over `±2ε` is less than 1.5 times
//!    that (a corner's turn is concentrated, an arc's keeps growing), at a
//!    local maximum; the corner is then placed at the intersection of the
//!    lines fitted to the two sides, which undoes the rounding of step 2.
//!    On an open piece (a wall broken by occlusion gaps) the turns near an
//!    end use the points up to the end, and a corner may lie as close as
//!    `ε/2` to it: a scan's shadow often begins right at a sharp tip, and
//!    the piece that ends there must keep its tip (the harness figures
//!    are in BENCHMARKS.md, 2026-12-17). A sharp turn over `±ε`
//!    that mostly cancels over `±2ε` is a spike, not a corner: the walk went
//!    out round a tuft of stray points and back (`despike` puts it back
//!    on the chord);
//! 4. [`simplify`]: Douglas–Peucker with tolerance `simplify · ε` between
//!    corners, so straight edges collapse to their end points.
//!
//! Corner policy for the spline: detected corners, and both ends of every
//! simplified segment longer than `straight · ε`, are C0 feature points;
//! two consecutive C0 points with nothing between give an exact straight
//! segment.

use glam::DVec2;

use super::grid::Grid;
use super::hull::segment_distance;

/// At most this many points of a centring window are used (an even subset).
pub const WINDOW_CAP: usize = 96;

/// Maximum number of centring passes.
pub const CENTRE_PASSES: usize = 4;

/// Resamples a polyline (closed: back to the start) at about `step` spacing.
pub fn resample(poly: &[DVec2], step: f64, closed: bool) -> Vec<DVec2> {
    if poly.len() < 2 || step.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return poly.to_vec();
    }
    let m = if closed { poly.len() } else { poly.len() - 1 };
    let mut out = vec![poly[0]];
    let mut carry = 0.0; // distance since the last emitted sample
    for i in 0..m {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let len = a.distance(b);
        if len <= 0.0 {
            continue;
        }
        let mut t = step - carry;
        while t < len {
            out.push(a + (b - a) * (t / len));
            t += step;
        }
        carry = len - (t - step);
    }
    if closed {
        if out.len() > 1 && out[out.len() - 1].distance(out[0]) < 0.5 * step {
            out.pop();
        }
    } else if out[out.len() - 1].distance(poly[poly.len() - 1]) > 1e-12 {
        out.push(poly[poly.len() - 1]);
    }
    out
}

fn at(poly: &[DVec2], i: isize, closed: bool) -> DVec2 {
    poly[index_clamped(poly.len(), i, closed)]
}

/// Sample `j` of a polyline of `n > 0` samples: wrapped around when
/// `closed`, clamped to the ends otherwise.
fn index_clamped(n: usize, j: isize, closed: bool) -> usize {
    if closed {
        j.rem_euclid(n as isize) as usize
    } else {
        j.clamp(0, n as isize - 1) as usize
    }
}

/// Sample `j` of a polyline of `n > 0` samples: wrapped around when
/// `closed`, `None` past an end otherwise.
fn index(n: usize, j: isize, closed: bool) -> Option<usize> {
    if closed {
        Some(j.rem_euclid(n as isize) as usize)
    } else {
        usize::try_from(j).ok().filter(|&j| j < n)
    }
}

/// Whether `t[i]` is the largest of `t[i - k ..= i + k]` (ties: the first).
fn is_peak(t: &[f64], i: usize, k: usize, closed: bool) -> bool {
    let ii = i as isize;
    (1..=k as isize)
        .flat_map(|d| [ii - d, ii + d])
        .filter_map(|j| index(t.len(), j, closed))
        .all(|j| t[j] < t[i] || (t[j] == t[i] && j > i))
}

/// Unit tangent at sample `i` from the chord between `i - k` and `i + k`.
pub fn tangent(poly: &[DVec2], i: usize, k: usize, closed: bool) -> DVec2 {
    let i = i as isize;
    let k = k as isize;
    let d = at(poly, i + k, closed) - at(poly, i - k, closed);
    d.try_normalize().unwrap_or(DVec2::X)
}

/// The points of a slice (and their heights) copied into the order of a
/// [`Grid`] over them, so that the centring windows read them contiguously.
#[derive(Debug, Clone)]
pub struct Sorted<'a> {
    grid: &'a Grid,
    xy: Vec<DVec2>,
    h: Option<Vec<f64>>,
    /// Per point (grid order): its ε-graph component, when known.
    comp: Option<Vec<u32>>,
}

impl<'a> Sorted<'a> {
    /// Copies `points` (and `heights`, one per point) into `grid`'s order;
    /// `grid` must have been built over `points`.
    pub fn new(grid: &'a Grid, points: &[DVec2], heights: Option<&[f64]>) -> Sorted<'a> {
        let order = grid.order();
        Sorted {
            grid,
            xy: super::grid::gather(points, order),
            h: heights.map(|h| super::grid::gather(h, order)),
            comp: None,
        }
    }

    /// Attaches each point's component (`comp[i]` for the `i`-th point
    /// given to [`Sorted::new`]), for [`Sorted::for_each_near_in`].
    pub fn with_components(mut self, comp: &[u32]) -> Self {
        if comp.len() == self.xy.len() {
            self.comp = Some(super::grid::gather(comp, self.grid.order()));
        }
        self
    }

    /// Whether the points carry heights above the mid-plane.
    pub fn has_heights(&self) -> bool {
        self.h.is_some()
    }

    /// Calls `f(point, height)` for every point of component `comp` (every
    /// point, when `comp` is `None` or components are unknown) in the grid
    /// cells covering the square of half-side `r` around `q` (a superset of
    /// the disc).
    pub fn for_each_near_in(
        &self,
        q: DVec2,
        r: f64,
        comp: Option<u32>,
        mut f: impl FnMut(DVec2, Option<f64>),
    ) {
        let labels = comp.and(self.comp.as_deref());
        self.grid.for_each_span(q, r, |span| {
            for j in span {
                if labels.is_some_and(|l| Some(l[j]) != comp) {
                    continue;
                }
                f(self.xy[j], self.h.as_ref().map(|h| h[j]));
            }
        });
    }
}

/// Moves each sample along its normal to the density peak of the normal
/// offsets of the `points` within `radius` (see the module doc for the
/// termination rule). Samples flagged in `fixed` stay. Returns the number
/// of passes made.
#[allow(clippy::too_many_arguments)]
pub fn centre(
    samples: &mut [DVec2],
    points: &[DVec2],
    heights: Option<&[f64]>,
    grid: &Grid,
    radius: f64,
    bandwidth: f64,
    closed: bool,
    fixed: &[bool],
) -> usize {
    let sorted = Sorted::new(grid, points, heights);
    centre_sorted(samples, &sorted, radius, bandwidth, closed, fixed)
}

/// [`centre`] over points already in grid order (one copy per slice
/// instead of one per loop).
pub fn centre_sorted(
    samples: &mut [DVec2],
    sorted: &Sorted,
    radius: f64,
    bandwidth: f64,
    closed: bool,
    fixed: &[bool],
) -> usize {
    let heights = sorted.h.as_deref();
    let n = samples.len();
    if n < 3 {
        return 0;
    }
    let k = 2;
    let mut offs: Vec<f64> = Vec::new();
    let mut hs: Vec<f64> = Vec::new();
    let mut scratch = Scratch::default();
    let mut passes = 0;
    let tol = radius * 0.02;
    let mut prev = samples.to_vec();
    // per sample, after the first pass: the slope of its wall fit (NaN
    // where there was none)
    let mut slope = vec![f64::NAN; n];
    // per sample: the support of the inclined-wall fit over the flat one's
    // the last time both were fitted
    let mut gain = vec![f64::INFINITY; n];
    // per sample: whether it or a sample of its tangent stencil (`± k`)
    // moved at least `tol` in the last pass; a sample whose stencil did not
    // move has the same window and normal as last time, and is done
    let mut active = vec![true; n];
    let mut moved = vec![false; n];
    for pass in 0..CENTRE_PASSES {
        passes += 1;
        prev.copy_from_slice(samples);
        let mut max_move: f64 = 0.0;
        // the first pass centres every other sample (the others follow
        // their neighbours, below): the windows overlap four-fold, and the
        // later passes centre every sample from there
        let stride = if pass == 0 { 2 } else { 1 };
        for i in (0..n).step_by(stride) {
            if fixed.get(i).copied().unwrap_or(false) || !active[i] {
                continue;
            }
            let t = tangent(&prev, i, k, closed);
            let nrm = t.perp();
            let b = prev[i];
            offs.clear();
            hs.clear();
            let r2 = radius * radius;
            // branch-free compaction: every candidate is written, the end
            // advances past the ones inside
            sorted.grid.for_each_span(b, radius, |span| {
                let xy = &sorted.xy[span.clone()];
                let mut k = offs.len();
                offs.resize(k + xy.len(), 0.0);
                match heights {
                    Some(h) => {
                        let h = &h[span][..xy.len()];
                        let mut kh = hs.len();
                        hs.resize(kh + xy.len(), 0.0);
                        for (p, &z) in xy.iter().zip(h) {
                            let d = *p - b;
                            offs[k] = d.dot(nrm);
                            hs[kh] = z;
                            let inside = usize::from(d.length_squared() <= r2);
                            k += inside;
                            kh += inside;
                        }
                        hs.truncate(kh);
                    }
                    None => {
                        for p in xy {
                            let d = *p - b;
                            offs[k] = d.dot(nrm);
                            k += usize::from(d.length_squared() <= r2);
                        }
                    }
                }
                offs.truncate(k);
            });
            // with heights: the inclined-wall model where it explains more
            // points than the flat one (a face remnant next to a wall must
            // not tilt it)
            // a few dozen points fix the band's middle; an even subset
            // bounds the cost of very dense slices
            if offs.len() > WINDOW_CAP {
                let stride = offs.len().div_ceil(WINDOW_CAP);
                let keep = |v: &mut Vec<f64>| {
                    let mut k = 0;
                    for j in (0..v.len()).step_by(stride) {
                        v[k] = v[j];
                        k += 1;
                    }
                    v.truncate(k);
                };
                keep(&mut offs);
                if !hs.is_empty() {
                    keep(&mut hs);
                }
            }
            // later passes start at the peak found by the last one, which
            // is where the sample now is
            let warm = pass > 0;
            let peak = if heights.is_some() {
                let flat = peak(&mut offs, bandwidth, warm.then_some(0.0), &mut scratch.w);
                // after the first pass, the inclined-wall model only where
                // it came close to being taken last time or where the
                // band, as the flat peak weighs it, leans across the slab:
                // elsewhere it cannot explain the `INCLINED_GAIN` times more
                // points it needs
                let lean = flat.map_or(f64::INFINITY, |f| {
                    band_lean(&offs, &hs, &scratch.w, f.0) / bandwidth
                });
                if warm && gain[i] < GAIN_FLAT && lean < LEAN_FLAT {
                    slope[i] = f64::NAN;
                    flat.map(|f| f.0)
                } else {
                    let start = warm.then_some((0.0, slope[i]));
                    let sloped = wall_fit(&offs, &hs, bandwidth, start, &mut scratch);
                    slope[i] = sloped.map_or(f64::NAN, |s| s.2);
                    // a sloped fit reaching outside the window is an
                    // extrapolation from points at one height: not a wall
                    let sloped = sloped.filter(|s| s.0.abs() <= radius).map(|s| (s.0, s.1));
                    gain[i] = match (sloped, flat) {
                        (Some(s), Some(f)) => s.1 / f.1,
                        _ => f64::INFINITY,
                    };
                    match (sloped, flat) {
                        (Some(s), Some(f)) => {
                            Some(if s.1 > INCLINED_GAIN * f.1 { s.0 } else { f.0 })
                        }
                        (s, f) => f.or(s).map(|x| x.0),
                    }
                }
            } else {
                peak(&mut offs, bandwidth, warm.then_some(0.0), &mut scratch.w).map(|x| x.0)
            };
            let Some(shift) = peak else {
                continue;
            };
            samples[i] = b + nrm * shift;
            max_move = max_move.max(shift.abs());
        }
        if stride == 2 {
            // each skipped sample moves by the mean of its neighbours'
            // moves and starts the next pass with their fits' state
            for i in (1..n).step_by(2) {
                if fixed.get(i).copied().unwrap_or(false) {
                    continue;
                }
                let j = if i + 1 < n {
                    i + 1
                } else if closed {
                    0
                } else {
                    i - 1
                };
                let d = 0.5 * ((samples[i - 1] - prev[i - 1]) + (samples[j] - prev[j]));
                samples[i] = prev[i] + d;
                max_move = max_move.max(d.length());
                slope[i] = 0.5 * (slope[i - 1] + slope[j]);
                gain[i] = gain[i - 1].max(gain[j]);
            }
        }
        if max_move < tol {
            break;
        }
        for (m, (s, p)) in moved.iter_mut().zip(samples.iter().zip(&prev)) {
            *m = s.distance_squared(*p) >= tol * tol;
        }
        stencil_any(&moved, k, closed, &mut active);
    }
    passes
}

/// `out[i]`: whether any of `flags[i - k ..= i + k]` is set (cyclic when
/// `closed`, clamped to the ends otherwise).
fn stencil_any(flags: &[bool], k: usize, closed: bool, out: &mut [bool]) {
    let n = flags.len();
    for (i, o) in out.iter_mut().enumerate() {
        *o = (0..=2 * k).any(|d| flags[index_clamped(n, (i + d) as isize - k as isize, closed)]);
    }
}

/// Below this lean (× the bandwidth, see [`band_lean`]) a centring window
/// after the first pass is taken as a wall standing straight across the
/// slab, unless the inclined model came close to being taken there the
/// last time both were fitted (see [`GAIN_FLAT`]): the flat peak alone, no
/// inclined-wall fit. Measured on the harness scenes (with the earlier
/// [`INCLINED_GAIN`] of 1.2): below a lean of 0.5 the inclined fit is taken
/// in fewer than 1 window in 1000; with both rules, 2/3 of all windows of
/// the 5M-point flange skip the fit.
pub const LEAN_FLAT: f64 = 0.25;

/// The inclined-wall fit is skipped (see [`LEAN_FLAT`]) only where, the
/// last time both models were fitted, it explained less than this many
/// times the flat peak's support (it needs [`INCLINED_GAIN`] to be taken).
pub const GAIN_FLAT: f64 = 1.05;

/// A centring window takes the inclined-wall model when its support (sum of
/// the final weights) exceeds this many times the flat peak's. Measured on
/// the 26 harness pairs (2026-12-16): 1.1 instead of 1.2 lowers the
/// Hausdorff p95 of 17 pairs (clean twisted 0.568 → 0.416, torus/z 0.186
/// → 0.114, stepped_shaft/x 0.264 → 0.250, scanner blob 1.47 → 1.27) and
/// raises it on 5 (scanner torus/x 1.61 → 1.72, pocket_block 1.55 → 1.59);
/// 1.15 lies between the two. Near-tangent walls (a cylinder cut close to
/// its edge) have windows of a few points along a steep slope, whose
/// inclined fit explains only 1.1–1.2 × the flat peak's support.
pub const INCLINED_GAIN: f64 = 1.1;

/// How far the band of a centring window shifts across the slab, as the
/// flat peak at `m` weighs its points (`w`): the weighted least-squares
/// slope of the offsets over the heights times twice the weighted spread
/// of the heights. 0 when the heights do not spread.
fn band_lean(offsets: &[f64], hs: &[f64], w: &[f64], m: f64) -> f64 {
    let n = offsets.len().min(hs.len()).min(w.len());
    let [s0, s1, s2, so, szo] = lane_sums::<5, 2>(n, |j| {
        let (o, z, wj) = (offsets[j] - m, hs[j], w[j]);
        let wz = wj * z;
        [wj, wz, wz * z, wj * o, wz * o]
    });
    let den = s0 * s2 - s1 * s1;
    if den > 1e-9 * s0 * s0 {
        let b = (s0 * szo - s1 * so) / den;
        b.abs() * 2.0 * den.sqrt() / s0
    } else {
        0.0
    }
}

/// Iterations of the mean shift / IRLS of [`density_peak`] and
/// [`wall_at_mid_plane`] at most.
pub const PEAK_ITERATIONS: usize = 12;

/// Reusable buffers of the centring estimators.
#[derive(Debug, Default)]
struct Scratch {
    /// Kernel weights, one per window point.
    w: Vec<f64>,
    /// De-sloped offsets of [`wall_fit`].
    r: Vec<f64>,
}

/// `e^(-x)` for `0 ≤ x` (clamped to 700; relative error below `1e-8`, far
/// below what the weights need): the Gaussian weights of the centring, inlined and branch-free so that the
/// weight loops vectorise, instead of a libm call per point. Range
/// reduction `x = n·ln 2 − r`, `|r| ≤ ln 2 / 2`, and the Taylor polynomial
/// of degree 7 of `e^r`; the same operations in the same order on every
/// platform, so results do not depend on the machine.
#[inline(always)]
fn exp_neg(x: f64) -> f64 {
    // round to nearest by the 1.5·2^52 trick (0 ≤ x·log2 e < 1010)
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    // ln 2 split in two (fdlibm): n·LN2_HI is exact for n < 2^11
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    let x = x.clamp(0.0, 700.0);
    let t = x * std::f64::consts::LOG2_E + MAGIC;
    let n = t.to_bits() & 0x7ff; // 0 ..= 1010
    let nf = t - MAGIC;
    let r = (nf * LN2_HI - x) + nf * LN2_LO;
    // Taylor polynomial of e^r to degree 7, by Horner's rule from the
    // highest coefficient (1/7!) down (a loop, not nested parentheses,
    // which rustfmt takes minutes over)
    const C: [f64; 8] = [
        1.0 / 5040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        1.0 / 2.0,
        1.0,
        1.0,
    ];
    let mut p = C[0];
    for &c in &C[1..] {
        p = c + r * p;
    }
    p * f64::from_bits((1023 - n) << 52)
}

/// `f(j)` summed over `j < n` in `L` interleaved partial sums (a fixed
/// order, so the result is the same on every run), `K` sums at once.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
pub(crate) fn lane_sums<const K: usize, const L: usize>(
    n: usize,
    f: impl Fn(usize) -> [f64; K],
) -> [f64; K] {
    let mut acc = [[0.0f64; L]; K];
    let full = n / L * L;
    let mut c = 0;
    while c < full {
        for l in 0..L {
            let v = f(c + l);
            for k in 0..K {
                acc[k][l] += v[k];
            }
        }
        c += L;
    }
    for j in full..n {
        let v = f(j);
        for k in 0..K {
            acc[k][j - full] += v[k];
        }
    }
    let mut out = [0.0; K];
    for k in 0..K {
        out[k] = acc[k].iter().sum();
    }
    out
}

/// The outermost density peak of the 1D `offsets` (positive: inwards), by
/// Gaussian mean shift with bandwidth `h` started at the outer edge (the
/// 5 % quantile, so that a stray point cannot trap it): the middle of a band
/// of samples, or the peak of the wall band at the edge of a filled face
/// (where a plain median would be pulled into the face). Where the density
/// is concave (near the peak) the step is the Newton step instead, which
/// reaches the same peak in two or three iterations rather than ten; it is
/// taken only while it is at most 4 mean-shift steps long, so the ascent
/// keeps to the peak it is climbing.
pub fn density_peak(offsets: &mut [f64], h: f64) -> Option<f64> {
    density_peak_support(offsets, h).map(|x| x.0)
}

/// [`density_peak`] and its support (the sum of the final kernel weights).
pub fn density_peak_support(offsets: &mut [f64], h: f64) -> Option<(f64, f64)> {
    peak(offsets, h, None, &mut Vec::new())
}

/// [`density_peak_support`] with a reusable weight buffer.
/// `start`: where the ascent starts instead of the outer edge.
fn peak(offsets: &mut [f64], h: f64, start: Option<f64>, w: &mut Vec<f64>) -> Option<(f64, f64)> {
    if offsets.is_empty() || h.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let inv = 1.0 / (2.0 * h * h);
    let n = offsets.len();
    w.clear();
    let mut m = match start {
        Some(m) => m,
        None => {
            // the 5 % quantile, selected in the weight buffer so that the
            // offsets keep their order (and their pairing with heights)
            w.extend_from_slice(offsets);
            let q = n / 20;
            *w.select_nth_unstable_by(q, f64::total_cmp).1
        }
    };
    let offsets = &*offsets;
    w.clear();
    w.resize(n, 0.0);
    let mut support = 0.0;
    for _ in 0..PEAK_ITERATIONS {
        for (wj, &o) in w.iter_mut().zip(offsets) {
            let d = o - m;
            *wj = exp_neg(d * d * inv);
        }
        let [sw, s1, s2] = lane_sums::<3, 4>(n, |j| {
            let d = offsets[j] - m;
            let wd = w[j] * d;
            [w[j], wd, wd * d]
        });
        if sw < 1e-9 {
            return None;
        }
        support = sw;
        // minus the density's curvature, in units of the mean-shift step
        let c = sw - 2.0 * inv * s2;
        let newton = c >= 0.25 * sw;
        let step = if newton { s1 / c } else { s1 / sw };
        m += step;
        // a Newton step leaves an error of about step²/h: below the
        // tolerance `1e-3·h` once the step is below `0.03·h`
        if step.abs() < if newton { 0.03 * h } else { 1e-3 * h } {
            break;
        }
    }
    Some((m, support))
}

/// Like [`density_peak`] for points with heights `hs` above the mid-plane:
/// the band is modelled as `offset = a + b·height` (a wall inclined to the
/// plane shifts across the slab) and `a`, the wall at the mid-plane, is
/// returned. Robust weighted least squares with Gaussian weights of
/// bandwidth `h`, started from the plain least-squares slope and the outer
/// edge of the de-sloped offsets; near the optimum (where the objective is
/// concave and the Newton step at most about 4 IRLS steps long) the Newton
/// step replaces the IRLS step, as in [`density_peak`].
pub fn wall_at_mid_plane(offsets: &[f64], hs: &[f64], h: f64) -> Option<f64> {
    wall_at_mid_plane_support(offsets, hs, h).map(|x| x.0)
}

/// [`wall_at_mid_plane`] and its support (sum of the final weights).
pub fn wall_at_mid_plane_support(offsets: &[f64], hs: &[f64], h: f64) -> Option<(f64, f64)> {
    wall_fit(offsets, hs, h, None, &mut Scratch::default()).map(|x| (x.0, x.1))
}

/// [`wall_at_mid_plane_support`] with reusable buffers, and the slope.
/// `start`: the `(a, b)` to start from instead of the outer edge and the
/// plain least-squares slope (a NaN slope: that one).
fn wall_fit(
    offsets: &[f64],
    hs: &[f64],
    h: f64,
    start: Option<(f64, f64)>,
    buf: &mut Scratch,
) -> Option<(f64, f64, f64)> {
    let n = offsets.len().min(hs.len());
    if n < 3 || h.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let (offsets, hs) = (&offsets[..n], &hs[..n]);
    // the weighted least-squares line of the sums; slope 0 when the heights
    // do not spread
    let solve = |sw: f64, sh: f64, shh: f64, so: f64, sho: f64| -> (f64, f64) {
        let den = sw * shh - sh * sh;
        let b = if den > 1e-9 * sw * sw {
            (sw * sho - sh * so) / den
        } else {
            0.0
        };
        ((so - b * sh) / sw, b)
    };
    let (mut a, mut b) = match start {
        Some((a, b)) if b.is_finite() => (a, b),
        _ => {
            let [sh, shh, so, sho] = lane_sums::<4, 2>(n, |j| {
                let (o, z) = (offsets[j], hs[j]);
                [z, z * z, o, z * o]
            });
            let (_, b0) = solve(n as f64, sh, shh, so, sho);
            match start {
                Some((a, _)) => (a, b0),
                None => {
                    let r = &mut buf.r;
                    r.clear();
                    r.extend(offsets.iter().zip(hs).map(|(&o, &z)| o - b0 * z));
                    let q = n / 20;
                    (*r.select_nth_unstable_by(q, f64::total_cmp).1, b0)
                }
            }
        }
    };
    let mut support = 0.0;
    let inv = 1.0 / (2.0 * h * h);
    let w = &mut buf.w;
    w.clear();
    w.resize(n, 0.0);
    for _ in 0..PEAK_ITERATIONS {
        for ((wj, &o), &z) in w.iter_mut().zip(offsets).zip(hs) {
            let e = o - a - b * z;
            *wj = exp_neg(e * e * inv);
        }
        // the IRLS sums, and Σ w·e²/h² · (1, z, z²) for the Newton step
        let [sw, sh, shh, so, sho, c0, c1, c2] = lane_sums::<8, 2>(n, |j| {
            let (o, z, wj) = (offsets[j], hs[j], w[j]);
            let e = o - a - b * z;
            let wz = wj * z;
            let wq = 2.0 * inv * wj * e * e;
            let wqz = wq * z;
            [wj, wz, wz * z, wj * o, wz * o, wq, wqz, wqz * z]
        });
        if sw < 1e-9 {
            return None;
        }
        let (ia, ib) = solve(sw, sh, shh, so, sho);
        let (mut a1, mut b1) = (ia, ib);
        let mut newton = false;
        let den = sw * shh - sh * sh;
        if den > 1e-9 * sw * sw {
            // Newton: (M − C)·δ = g with M the IRLS matrix, C the curvature
            // terms and g the IRLS right-hand side at (a, b)
            let (n00, n01, n11) = (sw - c0, sh - c1, shh - c2);
            let det = n00 * n11 - n01 * n01;
            if n00 >= 0.25 * sw && det >= 0.0625 * den {
                let g0 = so - a * sw - b * sh;
                let g1 = sho - a * sh - b * shh;
                let da = (n11 * g0 - n01 * g1) / det;
                let db = (n00 * g1 - n01 * g0) / det;
                if da.abs() <= 4.0 * (ia - a).abs() + 1e-3 * h {
                    a1 = a + da;
                    b1 = b + db;
                    newton = true;
                }
            }
        }
        // as in `peak`: the error after a Newton step is about step²/h
        let done = (a1 - a).abs() < if newton { 0.03 * h } else { 1e-3 * h };
        a = a1;
        b = b1;
        support = sw;
        if done {
            break;
        }
    }
    Some((a, support, b))
}

fn turn(poly: &[DVec2], i: usize, k: usize, closed: bool) -> f64 {
    let ii = i as isize;
    let p = poly[i];
    let a = p - at(poly, ii - k as isize, closed);
    let b = at(poly, ii + k as isize, closed) - p;
    match (a.try_normalize(), b.try_normalize()) {
        (Some(a), Some(b)) => a.perp_dot(b).atan2(a.dot(b)).abs(),
        _ => 0.0,
    }
}

/// The centroid of `pts` (not empty) and the sums of their squared
/// offsets from it: `(c, Σdx², Σdx·dy, Σdy²)`.
pub fn second_moments(pts: &[DVec2]) -> (DVec2, f64, f64, f64) {
    let c = pts.iter().copied().sum::<DVec2>() / pts.len() as f64;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = *p - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    (c, sxx, sxy, syy)
}

/// Least-squares line through `pts`: (centroid, unit direction).
pub fn fit_line(pts: &[DVec2]) -> Option<(DVec2, DVec2)> {
    if pts.len() < 2 {
        return None;
    }
    let (c, sxx, sxy, syy) = second_moments(pts);
    let ang = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let dir = DVec2::new(ang.cos(), ang.sin());
    (sxx + syy > 0.0).then_some((c, dir))
}

fn intersect(a: (DVec2, DVec2), b: (DVec2, DVec2)) -> Option<DVec2> {
    let den = a.1.perp_dot(b.1);
    if den.abs() < 1e-6 {
        return None;
    }
    let t = (b.0 - a.0).perp_dot(b.1) / den;
    Some(a.0 + a.1 * t)
}

/// `poly` with its spikes flattened, `None` when it has none (`t1`: the
/// turn over `± k` samples at each sample): a sample whose turn is at least
/// `corner_angle` and the largest within `± k` while the turn over `± 2k`
/// is less than half of it is the tip of an excursion out and back (a tuft
/// of stray points the rim walk went round, shorter than `2ε`), not a
/// corner; the samples within `± k` of it are put back on the chord between
/// its ends.
fn despike(
    poly: &[DVec2],
    t1: &[f64],
    k: usize,
    corner_angle: f64,
    closed: bool,
) -> Option<Vec<DVec2>> {
    let n = poly.len();
    if n < 4 * k + 1 {
        return None;
    }
    let mut out: Option<Vec<DVec2>> = None;
    for i in 0..n {
        if t1[i] < corner_angle || (!closed && (i < 2 * k || i + 2 * k >= n)) {
            continue;
        }
        if !is_peak(t1, i, k, closed) || turn(poly, i, 2 * k, closed) >= 0.5 * t1[i] {
            continue;
        }
        let ii = i as isize;
        let (Some(a), Some(b)) = (
            index(n, ii - k as isize, closed),
            index(n, ii + k as isize, closed),
        ) else {
            continue;
        };
        let out = out.get_or_insert_with(|| poly.to_vec());
        let (pa, pb) = (out[a], out[b]);
        for d in 1..2 * k as isize {
            if let Some(j) = index(n, ii - k as isize + d, closed) {
                out[j] = pa.lerp(pb, d as f64 / (2 * k) as f64);
            }
        }
    }
    out
}

/// Finds the corners of a resampled polyline with spacing `step` (see the
/// module doc), moves each to the intersection of its fitted sides and
/// removes the rounded samples next to it. Returns the new polyline and a
/// corner flag per sample.
pub fn find_corners(
    poly: &[DVec2],
    step: f64,
    eps: f64,
    corner_angle: f64,
    closed: bool,
) -> (Vec<DVec2>, Vec<bool>) {
    let n = poly.len();
    let k = ((eps / step).round() as usize).max(2);
    if n < if closed { 6 * k } else { 2 * k + 1 } {
        return (poly.to_vec(), vec![false; n]);
    }
    let turns = |poly: &[DVec2]| -> Vec<f64> { (0..n).map(|i| turn(poly, i, k, closed)).collect() };
    let mut t1 = turns(poly);
    let flat = despike(poly, &t1, k, corner_angle, closed);
    let poly = match &flat {
        Some(flat) => {
            t1 = turns(flat);
            &flat[..]
        }
        None => poly,
    };
    let mut cand = Vec::new();
    for i in 0..n {
        if !closed && (2 * i < k || 2 * (i + 1) > 2 * n - k) {
            continue;
        }
        if t1[i] < corner_angle {
            continue;
        }
        let t2 = turn(poly, i, 2 * k, closed);
        if t2 > 1.5 * t1[i] {
            continue;
        }
        // local maximum within ±k (ties: first)
        if is_peak(&t1, i, k, closed) {
            cand.push(i);
        }
    }
    if cand.is_empty() {
        return (poly.to_vec(), vec![false; n]);
    }
    // place each corner at the intersection of its fitted sides
    let m = cand.len();
    let mut corner_pos = Vec::with_capacity(m);
    for (ci, &i) in cand.iter().enumerate() {
        let gap_prev = if m == 1 {
            n
        } else if ci == 0 {
            if closed {
                i + n - cand[m - 1]
            } else {
                i
            }
        } else {
            i - cand[ci - 1]
        };
        let gap_next = if m == 1 {
            n
        } else if ci + 1 == m {
            if closed {
                cand[0] + n - i
            } else {
                n - 1 - i
            }
        } else {
            cand[ci + 1] - i
        };
        let reach_b = (3 * k).min(gap_prev / 2).max(k + 1);
        let reach_a = (3 * k).min(gap_next / 2).max(k + 1);
        let side = |from: isize, to: isize| -> Vec<DVec2> {
            (from..=to).map(|j| at(poly, j, closed)).collect()
        };
        let ii = i as isize;
        let before = side(ii - reach_b as isize, ii - k as isize);
        let after = side(ii + k as isize, ii + reach_a as isize);
        let p = match (fit_line(&before), fit_line(&after)) {
            (Some(a), Some(b)) => intersect(a, b)
                .filter(|q| q.distance(poly[i]) < 2.0 * eps)
                .unwrap_or(poly[i]),
            _ => poly[i],
        };
        corner_pos.push(p);
    }
    // rebuild: drop samples within k-1 of a corner, insert the corner
    let mut drop = vec![false; n];
    let mut is_corner = vec![None; n];
    for (ci, &i) in cand.iter().enumerate() {
        for d in 1..k as isize {
            for j in [i as isize - d, i as isize + d] {
                if let Some(j) = index(n, j, closed) {
                    drop[j] = true;
                }
            }
        }
        is_corner[i] = Some(ci);
    }
    let mut out = Vec::with_capacity(n);
    let mut flags = Vec::with_capacity(n);
    for i in 0..n {
        if let Some(ci) = is_corner[i] {
            out.push(corner_pos[ci]);
            flags.push(true);
        } else if !drop[i] {
            out.push(poly[i]);
            flags.push(false);
        }
    }
    (out, flags)
}

/// Savitzky–Golay smoothing (local quadratic, window `±m` samples) of the
/// samples between corners: removes the residual noise of [`centre`]
/// without flattening curvature. Windows never reach across a corner (they
/// shrink to stay inside the run); corners and, for open polylines, the two
/// ends stay.
pub fn smooth(pts: &[DVec2], corners: &[bool], m: usize, closed: bool) -> Vec<DVec2> {
    let n = pts.len();
    if n < 5 || m == 0 {
        return pts.to_vec();
    }
    // distance (in samples) to the nearest corner behind and ahead
    let big = n;
    let mut back = vec![big; n];
    let mut ahead = vec![big; n];
    let any = corners.iter().any(|c| *c);
    if any {
        let rounds = if closed { 2 } else { 1 };
        let mut last: Option<usize> = None;
        for r in 0..rounds * n {
            let i = r % n;
            if corners[i] {
                last = Some(r);
            }
            if let Some(l) = last {
                back[i] = back[i].min(r - l);
            }
        }
        let mut next: Option<usize> = None;
        for r in (0..rounds * n).rev() {
            let i = r % n;
            if corners[i] {
                next = Some(r);
            }
            if let Some(x) = next {
                ahead[i] = ahead[i].min(x - r);
            }
        }
    }
    if !closed {
        for i in 0..n {
            back[i] = back[i].min(i);
            ahead[i] = ahead[i].min(n - 1 - i);
        }
    }
    let mut out = pts.to_vec();
    for i in 0..n {
        let w = m.min(back[i]).min(ahead[i]);
        if w == 0 {
            continue;
        }
        // quadratic SG weights for a symmetric window of half-width w
        let wf = w as f64;
        let s2: f64 = (1..=w).map(|k| 2.0 * (k as f64).powi(2)).sum();
        let s4: f64 = (1..=w).map(|k| 2.0 * (k as f64).powi(4)).sum();
        let n0 = 2.0 * wf + 1.0;
        let den = n0 * s4 - s2 * s2;
        if den.abs() < 1e-12 {
            continue;
        }
        let mut acc = DVec2::ZERO;
        for k in -(w as isize)..=(w as isize) {
            let kk = (k * k) as f64;
            let c = (s4 - s2 * kk) / den;
            acc += at(pts, i as isize + k, closed) * c;
        }
        out[i] = acc;
    }
    out
}

fn dp(pts: &[DVec2], tol: f64, keep: &mut [bool], lo: usize, hi: usize) {
    // iterative to avoid deep recursion on long runs
    let mut stack = vec![(lo, hi)];
    while let Some((lo, hi)) = stack.pop() {
        if hi <= lo + 1 {
            continue;
        }
        let (a, b) = (pts[lo], pts[hi]);
        let mut best = (0.0, lo);
        for (j, &p) in pts.iter().enumerate().take(hi).skip(lo + 1) {
            let d = segment_distance(p, a, b);
            if d > best.0 {
                best = (d, j);
            }
        }
        if best.0 > tol {
            keep[best.1] = true;
            stack.push((lo, best.1));
            stack.push((best.1, hi));
        }
    }
}

/// Douglas–Peucker simplification keeping every flagged point; a closed
/// polyline without flags is split at its first point and at the point
/// farthest from it.
pub fn simplify(pts: &[DVec2], flags: &[bool], tol: f64, closed: bool) -> (Vec<DVec2>, Vec<bool>) {
    let n = pts.len();
    if n < 3 {
        return (pts.to_vec(), flags.to_vec());
    }
    let mut keep: Vec<bool> = flags.to_vec();
    let mut anchors: Vec<usize> = (0..n).filter(|&i| flags[i]).collect();
    if !closed {
        keep[0] = true;
        keep[n - 1] = true;
        anchors = (0..n).filter(|&i| keep[i]).collect();
    } else if anchors.is_empty() {
        let far = (0..n)
            .max_by(|&a, &b| {
                pts[a]
                    .distance_squared(pts[0])
                    .total_cmp(&pts[b].distance_squared(pts[0]))
            })
            .unwrap_or(0);
        keep[0] = true;
        keep[far] = true;
        anchors = vec![0, far];
        anchors.sort();
        anchors.dedup();
    } else if anchors.len() == 1 {
        let a = anchors[0];
        let opp = (a + n / 2) % n;
        keep[opp] = true;
        anchors.push(opp);
        anchors.sort();
    }
    // work on an unrolled copy so closed runs are contiguous
    let mut ext: Vec<DVec2> = pts.to_vec();
    if closed {
        ext.extend_from_slice(pts);
    }
    let mut keep_ext = vec![false; ext.len()];
    for (lo, hi) in runs_between(&anchors, n, closed) {
        dp(&ext, tol, &mut keep_ext, lo, hi);
    }
    for (i, k) in keep_ext.iter().enumerate() {
        if *k {
            keep[i % n] = true;
        }
    }
    select(pts, flags, |i| keep[i])
}

/// The runs between consecutive marked indices `marks` (sorted, of a
/// polyline of `n` points) as `(from, to)` with `to > from`; closed, the last
/// run wraps round to `marks[0] + n` (index it modulo `n`).
fn runs_between(
    marks: &[usize],
    n: usize,
    closed: bool,
) -> impl Iterator<Item = (usize, usize)> + '_ {
    let runs = if closed {
        marks.len()
    } else {
        marks.len().saturating_sub(1)
    };
    (0..runs).map(move |r| {
        let to = marks.get(r + 1).copied().unwrap_or(marks[0] + n);
        (marks[r], to)
    })
}

/// The points `i` with `keep(i)` and their flags.
fn select(pts: &[DVec2], flags: &[bool], keep: impl Fn(usize) -> bool) -> (Vec<DVec2>, Vec<bool>) {
    (0..pts.len())
        .filter(|&i| keep(i))
        .map(|i| (pts[i], flags[i]))
        .unzip()
}

/// True when every point of the run `a..=b` (indices mod `pts.len()`),
/// its two ends included, lies within `tol` of the run's least-squares line.
fn within_fitted_line(pts: &[DVec2], a: usize, b: usize, tol: f64) -> bool {
    let run: Vec<DVec2> = (a..=b).map(|j| pts[j % pts.len()]).collect();
    // `None`: the run is one point repeated, which any line through it fits
    fit_line(&run).is_none_or(|(c, dir)| run.iter().all(|&p| dir.perp_dot(p - c).abs() <= tol))
}

/// Collapses every run between two consecutive corners that is straight
/// within `tol` to its two corner points, so a straight edge comes back
/// exactly straight. Straight: every point within `tol` of the chord between
/// the corners, or every point and both corners within `tol` of the run's
/// least-squares line (a corner placed a noise width off the wall would
/// otherwise tilt the chord out of tolerance). Returns the new polyline and
/// flags.
pub fn collapse_straight_runs(
    pts: &[DVec2],
    flags: &[bool],
    tol: f64,
    closed: bool,
) -> (Vec<DVec2>, Vec<bool>) {
    let n = pts.len();
    let corners: Vec<usize> = (0..n).filter(|&i| flags[i]).collect();
    if corners.len() < 2 || n < 3 {
        return (pts.to_vec(), flags.to_vec());
    }
    let mut drop = vec![false; n];
    for (a, b) in runs_between(&corners, n, closed) {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (pts[a % n], pts[b % n]);
        let chord = (a + 1..b).all(|j| segment_distance(pts[j % n], pa, pb) <= tol);
        if chord || within_fitted_line(pts, a, b, tol) {
            for j in a + 1..b {
                drop[j % n] = true;
            }
        }
    }
    select(pts, flags, |i| !drop[i])
}

/// Splits every exact straight segment (both ends corners) longer than
/// `max_len` into equal pieces with corner points between, so that no knot
/// span of the spline is much longer than the rest (a straight edge stays
/// exactly straight; evaluators that sample per knot span stay accurate at
/// the corners).
pub fn split_long_straights(
    pts: &[DVec2],
    flags: &[bool],
    max_len: f64,
    closed: bool,
) -> (Vec<DVec2>, Vec<bool>) {
    let n = pts.len();
    let mut out = Vec::with_capacity(n);
    let mut f = Vec::with_capacity(n);
    for i in 0..n {
        out.push(pts[i]);
        f.push(flags[i]);
        if !closed && i + 1 == n {
            break;
        }
        let j = (i + 1) % n;
        let len = pts[i].distance(pts[j]);
        if flags[i] && flags[j] && len > max_len && max_len > 0.0 {
            let k = (len / max_len).ceil() as usize;
            for s in 1..k {
                out.push(pts[i] + (pts[j] - pts[i]) * (s as f64 / k as f64));
                f.push(true);
            }
        }
    }
    (out, f)
}

/// Marks both ends of every segment longer than `min_len` as corners, so
/// the spline keeps long straight runs exactly straight.
pub fn mark_straight_runs(pts: &[DVec2], flags: &mut [bool], min_len: f64, closed: bool) {
    let n = pts.len();
    let m = if closed { n } else { n.saturating_sub(1) };
    for i in 0..m {
        let j = (i + 1) % n;
        if pts[i].distance(pts[j]) > min_len {
            flags[i] = true;
            flags[j] = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square_outline(side: f64, step: f64) -> Vec<DVec2> {
        let c = [
            DVec2::new(0.0, 0.0),
            DVec2::new(side, 0.0),
            DVec2::new(side, side),
            DVec2::new(0.0, side),
        ];
        resample(&c, step, true)
    }

    #[test]
    fn resample_spacing_and_closure() {
        let s = square_outline(10.0, 0.5);
        assert_eq!(s.len(), 80);
        for i in 0..s.len() {
            let d = s[i].distance(s[(i + 1) % s.len()]);
            assert!(d <= 0.5 + 1e-9 && d > 0.3, "{d}");
        }
    }

    #[test]
    fn corners_of_a_rounded_square_are_recovered() {
        // a square whose corners were rounded with radius 0.4
        let mut pts = Vec::new();
        let r = 0.4;
        let side = 10.0;
        let centres = [
            DVec2::new(side - r, r),
            DVec2::new(side - r, side - r),
            DVec2::new(r, side - r),
            DVec2::new(r, r),
        ];
        for (q, c) in centres.iter().enumerate() {
            for j in 0..=8 {
                let a = (q as f64 - 1.0) * std::f64::consts::FRAC_PI_2
                    + j as f64 / 8.0 * std::f64::consts::FRAC_PI_2;
                pts.push(*c + DVec2::new(a.cos(), a.sin()) * r);
            }
        }
        let s = resample(&pts, 0.25, true);
        let (out, flags) = find_corners(&s, 0.25, 1.0, 35f64.to_radians(), true);
        let corners: Vec<DVec2> = out
            .iter()
            .zip(&flags)
            .filter(|(_, f)| **f)
            .map(|(p, _)| *p)
            .collect();
        assert_eq!(corners.len(), 4, "{corners:?}");
        for want in [
            DVec2::new(0.0, 0.0),
            DVec2::new(side, 0.0),
            DVec2::new(side, side),
            DVec2::new(0.0, side),
        ] {
            let d = corners
                .iter()
                .map(|c| c.distance(want))
                .fold(f64::INFINITY, f64::min);
            assert!(d < 0.02, "corner {want:?} missed by {d}");
        }
        let (simp, sf) = simplify(&out, &flags, 0.02, true);
        assert_eq!(simp.len(), 4);
        assert!(sf.iter().all(|f| *f));
    }

    #[test]
    fn a_circle_has_no_corners() {
        for r in [3.0, 10.0, 50.0] {
            let pts: Vec<DVec2> = (0..400)
                .map(|i| {
                    let a = i as f64 / 400.0 * std::f64::consts::TAU;
                    DVec2::new(a.cos(), a.sin()) * r
                })
                .collect();
            let s = resample(&pts, 0.25, true);
            let (_, flags) = find_corners(&s, 0.25, 1.0, 35f64.to_radians(), true);
            assert!(flags.iter().all(|f| !f), "radius {r}");
        }
    }

    #[test]
    fn a_spike_is_flattened_and_a_tip_is_kept() {
        let (eps, step) = (1.0, 0.25);
        let angle = 35f64.to_radians();
        // a straight wall along y = 0 with a tuft out to y = 0.6 and back
        // over 0.3 ε
        let wall = [
            DVec2::new(-10.0, 0.0),
            DVec2::new(-0.15, 0.0),
            DVec2::new(0.0, 0.6),
            DVec2::new(0.15, 0.0),
            DVec2::new(10.0, 0.0),
        ];
        let poly = resample(&wall, step, false);
        let (out, flags) = find_corners(&poly, step, eps, angle, false);
        assert!(!flags.iter().any(|&f| f), "a spike is no corner");
        let worst = out.iter().map(|p| p.y.abs()).fold(0.0, f64::max);
        assert!(worst < 0.05, "the spike is flattened: {worst}");
        // a tip with long straight sides stays
        let tip = [DVec2::new(-10.0, 0.0), DVec2::ZERO, DVec2::new(-10.0, 4.0)];
        let poly = resample(&tip, step, false);
        let (out, flags) = find_corners(&poly, step, eps, angle, false);
        assert_one_corner_at_origin(&out, &flags);
    }

    /// `find_corners` found exactly one corner, at the origin.
    fn assert_one_corner_at_origin(out: &[DVec2], flags: &[bool]) {
        let corners: Vec<DVec2> = (0..out.len())
            .filter(|&i| flags[i])
            .map(|i| out[i])
            .collect();
        assert_eq!(corners.len(), 1, "{corners:?}");
        assert!(corners[0].length() < 0.05, "{:?}", corners[0]);
    }

    #[test]
    fn an_open_piece_keeps_a_tip_next_to_its_end() {
        // a 40° tip at the origin, with only 1.25 ε of wall after it (the
        // scan's shadow begins there)
        let (eps, step) = (1.0, 0.25);
        let a = DVec2::new(-20.0, 0.0);
        let dir = DVec2::from_angle(140f64.to_radians());
        let b = dir * 1.25;
        let poly = resample(&[a, DVec2::ZERO, b], step, false);
        let (out, flags) = find_corners(&poly, step, eps, 35f64.to_radians(), false);
        assert_one_corner_at_origin(&out, &flags);
    }

    #[test]
    fn a_sample_stays_active_while_its_stencil_moves() {
        let mut flags = vec![false; 10];
        flags[0] = true;
        let mut out = vec![false; 10];
        stencil_any(&flags, 2, true, &mut out);
        let want = [
            true, true, true, false, false, false, false, false, true, true,
        ];
        assert_eq!(out, want, "closed: the stencil wraps around");
        stencil_any(&flags, 2, false, &mut out);
        let want = [
            true, true, true, false, false, false, false, false, false, false,
        ];
        assert_eq!(out, want, "open: clamped at the ends");
        flags[0] = false;
        stencil_any(&flags, 2, true, &mut out);
        assert!(out.iter().all(|&a| !a));
    }

    #[test]
    fn centring_moves_the_rim_to_the_band_middle() {
        // a band of points around y = 0, rim walk at y = -0.1
        let mut pts = Vec::new();
        for i in 0..2000 {
            let x = i as f64 * 0.01;
            let y = ((i * 7919) % 21) as f64 / 100.0 - 0.1; // -0.1..0.1
            pts.push(DVec2::new(x, y));
        }
        let grid = Grid::new(&pts, 0.5);
        let mut s: Vec<DVec2> = (0..60)
            .map(|i| DVec2::new(2.0 + i as f64 * 0.25, -0.1))
            .collect();
        let fixed = vec![false; s.len()];
        centre(&mut s, &pts, None, &grid, 0.5, 0.1, false, &fixed);
        for p in &s[2..58] {
            assert!(p.y.abs() < 0.02, "{p:?}");
        }
    }

    #[test]
    fn fast_exp_matches_libm() {
        for i in 0..=70_000 {
            let x = i as f64 * 0.01;
            let (got, want) = (exp_neg(x), (-x).exp());
            assert!((got - want).abs() <= 1e-8 * want, "{x}: {got} vs {want}");
        }
        assert_eq!(exp_neg(0.0), 1.0);
        assert!(exp_neg(1e6) < 1e-300);
    }

    #[test]
    fn peaks_match_plain_mean_shift() {
        // two bands: the outer one at 0.3 (weaker), the inner one at 1.0
        let mut rng = super::super::tests::Rng::new(11);
        let h = 0.1;
        let mut offs: Vec<f64> = (0..60).map(|_| 0.3 + 0.05 * rng.normal()).collect();
        offs.extend((0..120).map(|_| 1.0 + 0.05 * rng.normal()));
        // plain Gaussian mean shift from the 5 % quantile to convergence
        let mut sorted = offs.clone();
        sorted.sort_by(f64::total_cmp);
        let mut m = sorted[offs.len() / 20];
        for _ in 0..1000 {
            let (sw, swo) = offs.iter().fold((0.0, 0.0), |(a, b), &o| {
                let w = (-(o - m) * (o - m) / (2.0 * h * h)).exp();
                (a + w, b + w * o)
            });
            m = swo / sw;
        }
        let got = density_peak(&mut offs.clone(), h).unwrap();
        assert!((got - m).abs() < 2e-3 * h, "{got} vs {m}");
        assert!((got - 0.3).abs() < 0.05, "the outer band: {got}");
        // the sloped model on a wall inclined by 0.2 per unit height
        let hs: Vec<f64> = (0..200).map(|_| rng.uniform() - 0.5).collect();
        let wall: Vec<f64> = hs
            .iter()
            .map(|z| 0.5 + 0.2 * z + 0.03 * rng.normal())
            .collect();
        let a = wall_at_mid_plane(&wall, &hs, h).unwrap();
        assert!((a - 0.5).abs() < 0.01, "{a}");
    }

    #[test]
    fn smoothing_keeps_circles_and_corners() {
        let mut rng = super::super::tests::Rng::new(4);
        let r = 10.0;
        let noisy: Vec<DVec2> = (0..200)
            .map(|i| {
                let a = i as f64 / 200.0 * std::f64::consts::TAU;
                DVec2::new(a.cos(), a.sin()) * (r + 0.02 * rng.normal())
            })
            .collect();
        let s = smooth(&noisy, &[false; 200], 4, true);
        let rms = |v: &[DVec2]| {
            (v.iter().map(|p| (p.length() - r).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        assert!(rms(&s) < 0.6 * rms(&noisy), "{} {}", rms(&s), rms(&noisy));
        let mean: f64 = s.iter().map(|p| p.length()).sum::<f64>() / 200.0;
        assert!((mean - r).abs() < 0.002, "shrinks: {mean}");
        // a corner stays where it is
        let sq = resample(
            &[
                DVec2::ZERO,
                DVec2::new(4.0, 0.0),
                DVec2::new(4.0, 4.0),
                DVec2::new(0.0, 4.0),
            ],
            0.25,
            true,
        );
        let flags: Vec<bool> = sq
            .iter()
            .map(|p| {
                p.x.fract() == 0.0
                    && p.y.fract() == 0.0
                    && (p.x == 0.0 || p.x == 4.0)
                    && (p.y == 0.0 || p.y == 4.0)
            })
            .collect();
        let out = smooth(&sq, &flags, 4, true);
        for (a, b) in sq.iter().zip(&out) {
            assert!(a.distance(*b) < 1e-9);
        }
    }

    #[test]
    fn straight_runs_get_corner_flags() {
        let pts = vec![DVec2::ZERO, DVec2::new(10.0, 0.0), DVec2::new(10.0, 0.5)];
        let mut f = vec![false; 3];
        mark_straight_runs(&pts, &mut f, 5.0, false);
        assert_eq!(f, vec![true, true, false]);
        let mut f = vec![false; 3];
        mark_straight_runs(&pts, &mut f, 5.0, true);
        assert_eq!(f, vec![true, true, true]);
    }
}
