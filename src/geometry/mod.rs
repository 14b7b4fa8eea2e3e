//! Pure 2D geometry of one slice: feature points, loops and closed B-splines.
//!
//! Nothing here does I/O or spawns threads, so every step can be tested and
//! benchmarked alone. The entry point is [`extract_outline`]: the points of
//! one slice, projected to the slice plane, go in; every boundary loop comes
//! out as ordered feature points plus a closed cubic B-spline.
//!
//! The steps, each in its own module (paper §4 and where a real tool must go
//! beyond it, see `shared/PAPER.md`):
//!
//! 1. [`epsilon`]: the neighbourhood radius ε from the k-th-neighbour
//!    spacing; every other length is a multiple of ε.
//! 2. [`components`]: thinning to one centroid per `ε/3` cell, ε-graph
//!    components, outliers dropped and counted.
//! 3. [`paper`]: per component, the paper's iteration (Algorithm 1):
//!    convex hull ([`hull`]), one region per feature-polyline edge by
//!    shortest neighbour paths ([`regions`]), and for concave regions only
//!    the Delaunay empty circles of the region's points ([`voronoi`]) whose
//!    contact points are inserted — until every point lies within the
//!    band's thickness (+ ε/4) of its edge. A component that converges and
//!    encloses a hollow is a closed ring of wall points (*curve-like*): it
//!    gives one loop along the band, each long edge followed along its
//!    region's outer rim (`hug`). Convex rings cost no triangulation at all.
//! 4. Every other component — one that does not converge, one thicker than
//!    `band_width` ε (a filled patch, *area-like*), an open band, a small
//!    blob — is triangulated whole: [`voronoi`]'s rim walks give its outer
//!    boundary and its holes (which the outer iteration cannot reach); an
//!    open band is traced end to end by [`regions`] (shortest neighbour
//!    paths) and closed over its gap when plausible.
//! 5. [`refine`]: the boundary is moved into the middle of the noisy band,
//!    corners are recovered, straight runs simplified. A band of wall
//!    points whose cross-profile shows two density ridges is the two skins
//!    of a wall thinner than ε ([`skins`]): a ring band gives an outline
//!    and a hole, an open band the closed section of a rib.
//! 6. [`loops`]: open pieces chained over occlusion gaps (flagged, filled by
//!    [`bridge`]: an arc, a corner, a smooth curve or a straight span), nesting,
//!    orientation, splines.
//!
//! With each point's height above the mid-plane ([`extract_outline_slab`]),
//! [`slab`] first drops faces parallel to the plane and walls that end
//! before the mid-plane, and centring models inclined walls, so that the
//! result is the mid-plane section rather than the slab's shadow.
//!
//! [`regions`] also keeps the paper's own mean-distance concavity test
//! ([`regions::concave_regions`]); [`paper`] explains why the iteration tests
//! the largest distance instead.

pub mod bridge;
pub mod components;
pub mod epsilon;
pub mod grid;
pub mod hull;
pub mod loops;
pub mod paper;
pub mod refine;
pub mod regions;
pub mod skins;
pub mod slab;
pub mod small;
pub mod spline;
pub mod voronoi;

use std::borrow::Cow;

use glam::DVec2;
use serde::{Deserialize, Serialize};

pub use bridge::GapFill;
pub use spline::BSpline2;

use grid::{Grid, SortedGrid};
use loops::RawLoop;

/// Tuning of the feature-point extraction. `Default` serves every scene;
/// lengths are multiples of ε, so results follow a uniform scaling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExtractParams {
    /// Neighbour rank for the spacing statistic (see [`epsilon`]).
    pub knn: usize,
    /// ε = `eps_factor` × median k-th-neighbour distance (see [`epsilon`]).
    pub eps_factor: f64,
    /// Thinning cell, × ε.
    pub thin_cell: f64,
    /// Components with fewer input points are outliers.
    pub outlier_min_points: usize,
    /// … or with fewer than this fraction of the slice's points.
    pub outlier_min_fraction: f64,
    /// A component whose mean width `2A/P` is below this (× ε) is a band of
    /// wall points rather than a filled patch.
    pub band_width: f64,
    /// A band is a closed ring when its largest hollow covers at least this
    /// fraction of its outer area.
    pub hollow_fraction: f64,
    /// Holes of a filled patch smaller than this (× ε²) are sampling gaps.
    pub min_hole_area: f64,
    /// Spacing of the boundary samples, × ε.
    pub sample_step: f64,
    /// Radius of the centring window, × ε.
    pub centre_radius: f64,
    /// Bandwidth of the mean shift across the band, × ε.
    pub bandwidth: f64,
    /// Minimum turn of a corner, degrees.
    pub corner_angle_deg: f64,
    /// Half-width (samples) of the Savitzky–Golay smoothing after centring.
    pub smooth: usize,
    /// Douglas–Peucker tolerance, × ε.
    pub simplify: f64,
    /// A run between two corners within this distance (× ε) of its chord
    /// is a straight edge.
    pub straight_tol: f64,
    /// Segments longer than this (× ε) are kept exactly straight.
    pub straight: f64,
    /// Open pieces shorter than this (× ε) are dropped as fragments.
    pub min_piece: f64,
    /// Longest occlusion gap bridged between open pieces, × ε.
    pub max_gap: f64,
    /// Minimum roundness `4πA/P²` for closing an open piece over its gap.
    pub closure_roundness: f64,
    /// Cap-face test of [`slab`]: local height spread below this × the
    /// spread of a wall crossing the slab.
    pub face_std: f64,
    /// Crossing test of [`slab`]: minimum local fraction on each side of the
    /// mid-plane.
    pub cross_fraction: f64,
    /// A slab with more points is first thinned to about this many (an
    /// even subset chosen by a hash of the coordinates, so independent of
    /// the point order); 0 keeps every point. The default is twice
    /// [`epsilon::MAX_POINTS`], the density ε is measured at: denser
    /// sampling does not make ε smaller, and each centring window already
    /// uses at most [`refine::WINDOW_CAP`] points, so the extra points only
    /// cost time (measured on the 5M-point flange, BENCHMARKS.md).
    #[serde(default)]
    pub max_points: usize,
}

impl Default for ExtractParams {
    fn default() -> Self {
        ExtractParams {
            knn: 6,
            eps_factor: 6.0,
            thin_cell: 1.0 / 3.0,
            outlier_min_points: 10,
            outlier_min_fraction: 0.001,
            band_width: 1.5,
            hollow_fraction: 0.5,
            min_hole_area: 4.0,
            sample_step: 0.25,
            centre_radius: 0.5,
            bandwidth: 0.125,
            corner_angle_deg: 35.0,
            smooth: 4,
            simplify: 0.01,
            straight_tol: 0.05,
            straight: 5.0,
            min_piece: 4.0,
            max_gap: 20.0,
            closure_roundness: 0.2,
            face_std: 0.35,
            cross_fraction: 0.05,
            max_points: 2 * epsilon::MAX_POINTS,
        }
    }
}

/// A stretch of a loop that was bridged because no points were measured
/// there (occlusion); see [`bridge`] for how it is filled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GapSpan {
    /// Index of the last measured feature point before the gap.
    pub after_feature: usize,
    /// Straight distance between the two measured ends, in model units.
    pub length: f64,
    /// How the gap was filled.
    #[serde(default)]
    pub fill: GapFill,
    /// Feature points put in the gap (0 for a straight span): the gap runs
    /// from `after_feature` to `after_feature + inserted + 1` (cyclically).
    #[serde(default)]
    pub inserted: usize,
}

/// One boundary loop of a slice, in slice-plane (u, v) coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Loop2 {
    /// True when the loop closes on measured points (open sections are `false`).
    pub closed: bool,
    /// True when the loop is a hole (odd nesting depth).
    pub hole: bool,
    /// Ordered feature points (counter-clockwise for outer loops, clockwise for holes).
    pub feature_points: Vec<DVec2>,
    /// The interpolating closed cubic B-spline.
    pub spline: BSpline2,
    /// Occlusion gaps (not measured) and how each was filled.
    pub gaps: Vec<GapSpan>,
    /// Number of slice points that belong to this loop's component.
    pub points: usize,
}

/// Everything found in one slice.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SliceOutline {
    /// The loops, outer loops before the holes they contain.
    pub loops: Vec<Loop2>,
    /// Points dropped as outliers (components of too few points).
    pub outlier_points: usize,
    /// The neighbourhood radius ε used.
    pub epsilon: f64,
    /// Human-readable notes about degenerate input (e.g. "fewer than 3 points").
    pub notes: Vec<String>,
}

/// Finds every boundary loop of one slice's projected points, using each
/// point's height above the slice's mid-plane (`heights[i]` for
/// `points[i]`) to drop faces parallel to the plane and walls that do not
/// reach the mid-plane first (see [`slab`]). This gives the mid-plane
/// section rather than the slab's shadow.
pub fn extract_outline_slab(
    points: &[DVec2],
    heights: &[f64],
    params: &ExtractParams,
) -> SliceOutline {
    let n = points.len().min(heights.len());
    let (pts, hs) = finite_pairs(&points[..n], &heights[..n]);
    // a very dense slab is thinned to 4 × `max_points` for the slab tests
    // (a face parallel to the plane can hold most of a slab's points), and
    // what they keep to `max_points` (see there)
    let total = pts.len();
    let pre_cap = params.max_points.saturating_mul(PRE_FILTER_CAP);
    let (pts, hs) = if params.max_points > 0 && total > pre_cap {
        let keep = subsample_mask(&pts, &hs, pre_cap);
        (
            Cow::Owned(select(&pts, &keep)),
            Cow::Owned(select(&hs, &keep)),
        )
    } else {
        (pts, hs)
    };
    // the slab tests work at the raw sampling scale of the whole slab
    let Some(sp) = epsilon::estimate_capped(&pts, params.knn, params.eps_factor, usize::MAX) else {
        return extract_outline(points, params);
    };
    let eps = sp.epsilon;
    let (keep, stats) = slab::filter(
        &pts,
        &hs,
        eps * params.thin_cell,
        eps * params.centre_radius,
        params.face_std,
        params.cross_fraction,
    );
    // what the tests keep, thinned to `max_points` in the same pass
    let n_kept = keep.iter().filter(|&&k| k).count();
    let limit = (params.max_points > 0 && n_kept > params.max_points)
        .then(|| subsample_limit(params.max_points, n_kept));
    let (mut kept, mut kept_h) = (Vec::new(), Vec::new());
    for ((&p, &h), _) in pts.iter().zip(hs.iter()).zip(&keep).filter(|x| *x.1) {
        if limit.is_none_or(|l| subsample_hash(p, h) < l) {
            kept.push(p);
            kept_h.push(h);
        }
    }
    let dropped = stats.face_points + stats.non_crossing_points + stats.shallow_points;
    let mut out = extract(&kept, Some(&kept_h), params);
    if pts.len() < total || kept.len() + dropped < pts.len() {
        out.notes.push(format!(
            "thinned: {} of its {total} points used (max_points {})",
            kept.len(),
            params.max_points
        ));
    }
    if stats.face_points > 0 {
        out.notes.push(format!(
            "{} points of faces parallel to the plane left out",
            stats.face_points
        ));
    }
    if stats.non_crossing_points > 0 {
        out.notes.push(format!(
            "{} points of walls not reaching the mid-plane left out",
            stats.non_crossing_points
        ));
    }
    if stats.shallow_points > 0 {
        out.notes.push(format!(
            "{} points of surfaces at a shallow angle, away from where they cross the mid-plane, left out",
            stats.shallow_points
        ));
    }
    out
}

/// The points and heights (paired by index) whose point and height are both
/// finite: the input itself when all are (no copy of a large slab).
fn finite_pairs<'a>(points: &'a [DVec2], heights: &'a [f64]) -> (Cow<'a, [DVec2]>, Cow<'a, [f64]>) {
    let finite = |(p, h): (&DVec2, &f64)| p.is_finite() && h.is_finite();
    if points.iter().zip(heights).all(finite) {
        return (Cow::Borrowed(points), Cow::Borrowed(heights));
    }
    let (p, h): (Vec<DVec2>, Vec<f64>) = points
        .iter()
        .zip(heights)
        .filter(|&x| finite(x))
        .map(|(p, h)| (*p, *h))
        .unzip();
    (Cow::Owned(p), Cow::Owned(h))
}

/// [`extract_outline_slab`] thins a slab to this many times
/// [`ExtractParams::max_points`] before its slab tests.
const PRE_FILTER_CAP: usize = 4;

/// The items of `v` whose `keep` flag is set.
fn select<T: Copy>(v: &[T], keep: &[bool]) -> Vec<T> {
    v.iter().zip(keep).filter(|x| *x.1).map(|x| *x.0).collect()
}

/// A mask keeping about `cap` of the points, each chosen by a hash of its
/// coordinates and height: the same points whatever their order, spread
/// evenly whatever the scan pattern.
fn subsample_mask(points: &[DVec2], heights: &[f64], cap: usize) -> Vec<bool> {
    let limit = subsample_limit(cap, points.len());
    points
        .iter()
        .zip(heights)
        .map(|(&p, &h)| subsample_hash(p, h) < limit)
        .collect()
}

/// The hash threshold of [`subsample_mask`] keeping about `cap` of `n` points.
fn subsample_limit(cap: usize, n: usize) -> u64 {
    let frac = cap as f64 / n.max(1) as f64;
    (frac * u64::MAX as f64) as u64
}

/// The hash of [`subsample_mask`]: a point's coordinates and height.
fn subsample_hash(p: DVec2, h: f64) -> u64 {
    let mut z = p.x.to_bits() ^ p.y.to_bits().rotate_left(21) ^ h.to_bits().rotate_left(42);
    // splitmix64 finaliser
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

/// Components whose bounding box is smaller than this (× ε) are tried as a
/// small closed loop ([`small`]): below about three ε a ring's hollow is
/// covered by its ε/3 thinning cells and the rim walks close over it.
pub const SMALL_EXTENT: f64 = 3.0;

/// A component holding fewer raw points than this per occupied thinning
/// cell is clutter, not a surface: a curve sampled at the slice's median
/// spacing puts about six points in each ε/3 cell it crosses (ε/3 is two
/// k-th-neighbour distances, six along-curve spacings at k = 6), one at the
/// 90th-percentile spacing ε is also held to about three; scattered
/// outliers one.
pub const CLUTTER_PER_CELL: f64 = 2.0;

/// Finds every boundary loop of one slice's projected points.
pub fn extract_outline(points: &[DVec2], params: &ExtractParams) -> SliceOutline {
    extract(points, None, params)
}

/// The extraction, with optional heights (finite, one per point) for the
/// centring step.
fn extract(points: &[DVec2], heights: Option<&[f64]>, params: &ExtractParams) -> SliceOutline {
    let r = extract_raw(points, heights, params, true);
    SliceOutline {
        loops: loops::assemble(r.loops),
        outlier_points: r.outlier_points,
        epsilon: r.epsilon,
        notes: r.notes,
    }
}

/// A slice's loops before nesting ([`extract_raw`]), with the rest of what
/// [`SliceOutline`] reports.
#[derive(Debug, Default)]
struct RawOutline {
    loops: Vec<RawLoop>,
    outlier_points: usize,
    epsilon: f64,
    notes: Vec<String>,
}

/// The extraction up to the loops' nesting. `split_parts`: whether an
/// ε-component may be split into the parts it joins ([`split_parts`];
/// off inside that split, which runs this on each part).
fn extract_raw(
    points: &[DVec2],
    heights: Option<&[f64]>,
    params: &ExtractParams,
    split_parts: bool,
) -> RawOutline {
    let mut out = RawOutline::default();
    // the input itself unless some point must go
    let (pts, heights): (Cow<[DVec2]>, Option<Cow<[f64]>>) = match heights {
        Some(h) if h.len() == points.len() => {
            let (p, h) = finite_pairs(points, h);
            (p, Some(h))
        }
        _ if points.iter().all(|p| p.is_finite()) => (Cow::Borrowed(points), None),
        _ => (
            Cow::Owned(points.iter().copied().filter(|p| p.is_finite()).collect()),
            None,
        ),
    };
    let heights = heights.as_deref();
    if pts.len() < points.len() {
        out.notes.push(format!(
            "{} non-finite points ignored",
            points.len() - pts.len()
        ));
    }
    if pts.len() < 3 {
        out.notes
            .push(format!("fewer than 3 points ({})", pts.len()));
        out.outlier_points = pts.len();
        return out;
    }
    let Some(spacing) = epsilon::estimate(&pts, params.knn, params.eps_factor) else {
        out.notes
            .push("points coincide: no neighbourhood radius".to_string());
        out.outlier_points = pts.len();
        return out;
    };
    let eps = spacing.epsilon;
    out.epsilon = eps;

    // closed loops apart from everything else at the sampling scale
    // (`small`): a small hole near an edge, a pin beside a wall; their
    // points leave the slice before the ε-scale steps, which would join them
    let fine = spacing.median_knn * small::FINE_SCALE;
    let (mut small_loops, rest) = split_small_loops(&pts, fine, eps, params);
    let (pts, heights): (Cow<[DVec2]>, Option<Cow<[f64]>>) = match rest {
        None => (pts, heights.map(Cow::Borrowed)),
        Some(keep) => (
            Cow::Owned(select(&pts, &keep)),
            heights.map(|h| Cow::Owned(select(h, &keep))),
        ),
    };
    let heights = heights.as_deref();
    if pts.is_empty() {
        out.loops = small_loops;
        return out;
    }
    // thin, then components of the ε-graph over the centroids
    let mut graph = EpsComponents::of(&pts, eps, params);
    // closed curves that ε joins to others but the sampling keeps apart
    // (`split_closed_parts`): parts side by side, a hole near an edge, the
    // two skins of a thin wall; found on their own points, which leave
    // (and the rest's components are taken again)
    let (pts, heights): (Cow<[DVec2]>, Option<Cow<[f64]>>) = if split_parts {
        let (found, rest) = split_closed_parts(&pts, heights, &graph, fine, params);
        for n in found.notes {
            if !out.notes.contains(&n) {
                out.notes.push(n);
            }
        }
        out.outlier_points += found.outlier_points;
        small_loops.extend(found.loops);
        match rest {
            None => (pts, heights.map(Cow::Borrowed)),
            Some(keep) => {
                let rest = select(&pts, &keep);
                if rest.is_empty() {
                    out.loops = small_loops;
                    return out;
                }
                graph = EpsComponents::of(&rest, eps, params);
                (
                    Cow::Owned(rest),
                    heights.map(|h| Cow::Owned(select(h, &keep))),
                )
            }
        }
    } else {
        (pts, heights.map(Cow::Borrowed))
    };
    let heights = heights.as_deref();
    let EpsComponents {
        thinned,
        labels,
        count,
    } = graph;
    let mut weight = vec![0usize; count];
    let mut lo = vec![DVec2::splat(f64::INFINITY); count];
    let mut hi = vec![DVec2::splat(f64::NEG_INFINITY); count];
    for (i, &l) in labels.iter().enumerate() {
        let l = l as usize;
        weight[l] += thinned.weight[i] as usize;
        lo[l] = lo[l].min(thinned.points[i]);
        hi[l] = hi[l].max(thinned.points[i]);
    }
    let few: Vec<bool> = (0..count)
        .map(|c| {
            components::is_outlier(
                weight[c],
                pts.len(),
                params.outlier_min_points,
                params.outlier_min_fraction,
            )
        })
        .collect();
    // a component under 2ε, too small for the ε-scale steps to read its
    // shape, is clutter when its points are scattered over an area rather
    // than along curves (`components::scatter`, at the sampling scale)
    let tiny: Vec<bool> = (0..count)
        .map(|c| !few[c] && lo[c].distance(hi[c]) < 2.0 * eps)
        .collect();
    let scattered: Vec<bool> = if tiny.iter().any(|&t| t) {
        let mut cpts: Vec<Vec<DVec2>> = vec![Vec::new(); count];
        for (i, &ci) in thinned.centroid.iter().enumerate() {
            let c = labels[ci as usize] as usize;
            if tiny[c] {
                cpts[c].push(pts[i]);
            }
        }
        (0..count)
            .map(|c| tiny[c] && components::scatter(&cpts[c], fine) >= components::CURVE_SCATTER)
            .collect()
    } else {
        vec![false; count]
    };
    let outlier: Vec<bool> = (0..count).map(|c| few[c] || scattered[c]).collect();
    // components a few ε across that close around a hollow (`small`):
    // below the scale the steps after this one read, so taken here
    let mut cells = vec![0usize; count];
    for &l in &labels {
        cells[l as usize] += 1;
    }
    let small_comp: Vec<bool> = (0..count)
        .map(|c| {
            lo[c].distance(hi[c]) < SMALL_EXTENT * eps
                && weight[c] >= small::MIN_SAMPLES
                && weight[c] as f64 >= CLUTTER_PER_CELL * cells[c] as f64
        })
        .collect();
    let mut outlier = outlier;
    let mut taken = vec![false; count];
    if small_comp.iter().any(|&b| b) {
        let comp_of = |i: usize| labels[thinned.centroid[i] as usize] as usize;
        let found = small_loops_among(&pts, comp_of, &small_comp, fine, eps, params);
        for (c, l) in found {
            small_loops.push(l);
            outlier[c] = false;
            taken[c] = true;
        }
    }
    out.outlier_points += (0..count)
        .filter(|&c| outlier[c])
        .map(|c| weight[c])
        .sum::<usize>();

    // keep the non-outlier centroids, grouped by component
    let keep: Vec<usize> = (0..thinned.points.len())
        .filter(|&i| !outlier[labels[i] as usize] && !taken[labels[i] as usize])
        .collect();
    if keep.is_empty() && small_loops.is_empty() {
        out.notes.push("only outliers".to_string());
        return out;
    }
    let kpts: Vec<DVec2> = keep.iter().map(|&i| thinned.points[i]).collect();
    let klab: Vec<u32> = keep.iter().map(|&i| labels[i]).collect();
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (i, &l) in klab.iter().enumerate() {
        members[l as usize].push(i);
    }

    let raw_grid = Grid::new(&pts, eps * params.centre_radius);
    // each raw point's component, so that a band's skins are looked for
    // among its own points only
    let raw_comp: Vec<u32> = thinned
        .centroid
        .iter()
        .map(|&c| labels[c as usize])
        .collect();
    let raw = refine::Sorted::new(&raw_grid, &pts, heights).with_components(&raw_comp);
    let mut raw_loops: Vec<RawLoop> = small_loops;
    let mut open_pieces: Vec<RawLoop> = Vec::new();

    // The paper's iteration per piece (see `paper`): a closed ring whose
    // points all lie along its feature polyline costs no triangulation
    // beyond its concave regions; any other piece (a filled patch, a band
    // with slots narrower than ε, an open band, a blob) goes to the
    // whole-piece triangulation below, which also finds holes.
    let cell = params.thin_cell * eps;
    let mut whole: Vec<usize> = Vec::new();
    let mut graphs: Vec<Option<regions::EpsGraph>> = vec![None; count];
    for (c, list) in members.iter().enumerate() {
        if list.is_empty() || outlier[c] {
            continue;
        }
        let mpts: Vec<DVec2> = list.iter().map(|&i| kpts[i]).collect();
        // the piece's mean thickness: occupied thinning cells over the hull
        // perimeter (for a band along a convex outline, its width; larger
        // for a filled patch, which goes to the triangulation directly)
        let material = mpts.len() as f64 * cell * cell;
        let h = hull::convex_hull(&mpts);
        let perimeter: f64 = (0..h.len())
            .map(|i| mpts[h[i]].distance(mpts[h[(i + 1) % h.len()]]))
            .sum();
        let thickness = material / perimeter.max(1e-300);
        if h.len() < 3 || thickness >= params.band_width * eps {
            whole.extend_from_slice(list);
            continue;
        }
        // every point within the band's thickness (and a quarter ε of
        // slack) of the polyline; shallower dips are followed by `hug`
        let tol = thickness + 0.25 * eps;
        let g = regions::eps_graph(&mpts, eps);
        let fp = paper::feature_polyline_from(&mpts, &g, h, eps, tol, paper::MAX_ROUNDS);
        let Some(fp) = fp.filter(|f| f.converged) else {
            whole.extend_from_slice(list);
            graphs[c] = Some(g);
            continue;
        };
        let support = weight[c];
        let poly = start_mid_edge(hug(&mpts, &fp, 0.5 * eps));
        let area = hull::signed_area(&poly);
        if area - material >= params.hollow_fraction * area {
            raw_loops.extend(ring_loops(
                &poly,
                &raw,
                c as u32,
                support,
                eps,
                params,
                &mut out.notes,
            ));
        } else {
            // no hollow: an open band, or a small filled blob — the rim
            // walks below tell which
            whole.extend_from_slice(list);
            graphs[c] = Some(g);
        }
    }

    let wpts: Vec<DVec2> = whole.iter().map(|&i| kpts[i]).collect();
    let wlab: Vec<u32> = whole.iter().map(|&i| klab[i]).collect();
    let walks = if wpts.is_empty() {
        Vec::new()
    } else if let Some(w) = voronoi::rim_walks(&wpts, eps) {
        w
    } else {
        out.notes.push("points are collinear".to_string());
        Vec::new()
    };
    let mut by_comp: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (wi, w) in walks.iter().enumerate() {
        if let Some(&v) = w.vertices.first() {
            by_comp[wlab[v as usize] as usize].push(wi);
        }
    }
    for (c, ws) in by_comp.iter().enumerate() {
        if ws.is_empty() || outlier[c] {
            continue;
        }
        let outer = ws
            .iter()
            .copied()
            .min_by(|&a, &b| walks[a].area.total_cmp(&walks[b].area));
        let Some(outer) = outer.filter(|&o| walks[o].area < 0.0) else {
            continue;
        };
        let holes: Vec<usize> = ws
            .iter()
            .copied()
            .filter(|&w| walks[w].area > 0.0)
            .collect();
        let outer_area = -walks[outer].area;
        let hole_area: f64 = holes.iter().map(|&h| walks[h].area).sum();
        let perim: f64 = walks[outer].length + holes.iter().map(|&h| walks[h].length).sum::<f64>();
        let width = 2.0 * (outer_area - hole_area).max(0.0) / perim.max(1e-300);
        let poly = |w: usize| -> Vec<DVec2> {
            // reversed: material on the left
            walks[w]
                .vertices
                .iter()
                .rev()
                .map(|&v| wpts[v as usize])
                .collect()
        };
        let support = weight[c];
        let biggest = holes.iter().map(|&h| walks[h].area).fold(0.0f64, f64::max);
        let hollow = biggest >= params.hollow_fraction * outer_area;
        // A band around a hollow is one wall even when it is wider than
        // `band_width` ε, once the slab tests have run: what they leave of a
        // slab is walls crossing the mid-plane, and a wide band of them is
        // a noisy wall (its cross-profile one peak) or a surface inclined
        // to the plane (its section where it crosses the mid-plane), both
        // found by the centring; its outer and inner rims are not an
        // outline and a hole.
        if width < params.band_width * eps || (hollow && heights.is_some()) {
            if hollow {
                let l = ring_loops(
                    &poly(outer),
                    &raw,
                    c as u32,
                    support,
                    eps,
                    params,
                    &mut out.notes,
                );
                raw_loops.extend(l);
            } else {
                let mpts: Vec<DVec2> = members[c].iter().map(|&i| kpts[i]).collect();
                // the graph the paper's iteration built, if it ran here
                let g = graphs[c]
                    .take()
                    .unwrap_or_else(|| regions::eps_graph(&mpts, eps));
                match open_band(&mpts, &g, &raw, c as u32, eps, params) {
                    Some((l, true)) => raw_loops.push(RawLoop { support, ..l }),
                    Some((l, false)) => open_pieces.push(RawLoop { support, ..l }),
                    None => {}
                }
            }
        } else {
            if let Some(l) = boundary_loop(&poly(outer), true, &raw, eps, params) {
                raw_loops.push(RawLoop { support, ..l });
            }
            for &h in &holes {
                if walks[h].area < params.min_hole_area * eps * eps {
                    continue;
                }
                if let Some(l) = boundary_loop(&poly(h), true, &raw, eps, params) {
                    raw_loops.push(RawLoop { support: 0, ..l });
                }
            }
        }
    }
    // fragments (remnants of a cap face, stray scan-line hits) carry no
    // wall, unless they continue a longer piece across a gap
    let open_pieces = loops::drop_fragments(
        open_pieces,
        params.min_piece * eps,
        params.max_gap * eps,
        eps,
    );
    raw_loops.extend(loops::chain_open(
        open_pieces,
        params.max_gap * eps,
        params.closure_roundness,
        eps,
    ));
    // what an open loop means, said once: the data does not close it
    let open = raw_loops.iter().filter(|l| !l.closed).count();
    if open > 0 {
        out.notes.push(format!(
            "{open} open loop(s): a band that does not close on measured points and was not bridged \
             (a surface seen from one side only, or a wall thinner than the sampling separates)"
        ));
    }
    out.loops = raw_loops;
    out
}

/// The ε-graph's components of a slice's points as the extraction reads
/// them: over the centroids of thinning cells ε/3 wide (a raw point's
/// ε-disc holds dozens of others).
struct EpsComponents {
    thinned: components::Thinned,
    /// Component of each centroid.
    labels: Vec<u32>,
    count: usize,
}

impl EpsComponents {
    fn of(pts: &[DVec2], eps: f64, params: &ExtractParams) -> Self {
        let thinned = components::thin(pts, eps * params.thin_cell);
        let (labels, count) = components::components(&thinned.points, eps);
        EpsComponents {
            thinned,
            labels,
            count,
        }
    }
}

/// Closed curves that one ε-component joins to other points although the
/// sampling keeps them apart: their loops, and which points of `pts`
/// remain (`None`: all).
///
/// ε is about 18 along-curve spacings, so two parts (two legs of a figure,
/// parts side by side, a hole near an edge, the two skins of a thin wall)
/// closer than that share one ε-component, and one outline is drawn around
/// both. At a chain radius near the sampling scale (from `fine`, the chain
/// radius of [`small`], down by [`PART_SCALES`] steps of √2) they are apart
/// when no sample pair across the gap is closer than that. That alone also
/// splits a wall at a sampling gap, so a piece is taken out only on the
/// evidence that it is a closed curve of its own: it holds at least
/// [`small::MIN_SAMPLES`] points, and extracted on its own points it closes
/// into loops on measured points alone (no open piece, no bridged gap, and
/// every stretch of each loop within the chain radius of one of its points)
/// around a hollow (its outline encloses at least
/// [`ExtractParams::hollow_fraction`] of its area outside the cells its
/// points occupy at the sampling scale, the chain radius over
/// [`small::FINE_SCALE`]: a section of a surface, not a blob of clutter or
/// a remnant of a face). A closed curve is an r-sample of itself at its own
/// chain radius, so the sampling separates it from a neighbour farther away
/// than that, as curve reconstruction needs; pieces that fail stay with
/// the rest of their component for the ε-scale steps (which chain a wall
/// across its gaps).
fn split_closed_parts(
    pts: &[DVec2],
    heights: Option<&[f64]>,
    graph: &EpsComponents,
    fine: f64,
    params: &ExtractParams,
) -> (RawOutline, Option<Vec<bool>>) {
    let mut found = RawOutline::default();
    if pts.len() < 2 * small::MIN_SAMPLES
        || fine.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
    {
        return (found, None);
    }
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); graph.count];
    for (i, &c) in graph.thinned.centroid.iter().enumerate() {
        members[graph.labels[c as usize] as usize].push(i);
    }
    let mut keep = vec![true; pts.len()];
    let mut any = false;
    for m in members.iter().filter(|m| m.len() >= 2 * small::MIN_SAMPLES) {
        let sub: Vec<DVec2> = m.iter().map(|&i| pts[i]).collect();
        let sub_h: Option<Vec<f64>> = heights.map(|h| m.iter().map(|&i| h[i]).collect());
        for step in 0..PART_SCALES {
            let chain = fine * std::f64::consts::FRAC_1_SQRT_2.powi(step as i32);
            let first = found.loops.len();
            let taken = closed_parts_at(&sub, sub_h.as_deref(), chain, params, &mut found);
            if !taken.is_empty() {
                let mut is_taken = vec![false; sub.len()];
                for &j in &taken {
                    is_taken[j] = true;
                }
                // the points the chain radius left beside a part's band (the
                // tails of its spread across the band) are its points too
                let tube = band_tube(&sub, &is_taken, &found.loops[first..], chain);
                for (j, &t) in is_taken.iter().enumerate() {
                    if t || tube.contains(sub[j]) {
                        keep[m[j]] = false;
                    }
                }
                any = true;
                break;
            }
        }
    }
    (found, any.then_some(keep))
}

/// The band around loops taken out by [`split_closed_parts`]: within
/// `TUBE_SPREADS` root-mean-square distances of the part's own points from
/// its loops (plus half a chain radius, the sampling of the loops). A
/// part's points spread across its band; the chain radius at which it came
/// apart from the rest of its ε-component leaves the sparse tails of that
/// spread behind (on a sphere's cap, where the band is as wide as ε, a few
/// percent of it), and extracted alone they would trace loops of their
/// own. A second curve the sampling separates (the other skin of a thin
/// wall) lies farther out than the band's spread and stays.
struct BandTube {
    samples: SortedGrid,
    radius: f64,
}

/// Root-mean-square distances of a taken part's points from its loops
/// within which the rest of its ε-component belongs to it ([`BandTube`]).
const TUBE_SPREADS: f64 = 3.0;

impl BandTube {
    fn contains(&self, p: DVec2) -> bool {
        let mut hit = false;
        self.samples
            .for_each_within(p, self.radius, |_, _| hit = true);
        hit
    }
}

fn band_tube(sub: &[DVec2], taken: &[bool], loops: &[RawLoop], chain: f64) -> BandTube {
    let step = 0.5 * chain;
    let mut samples = Vec::new();
    for l in loops {
        let n = l.points.len();
        for i in 0..n {
            let (a, b) = (l.points[i], l.points[(i + 1) % n]);
            let k = (a.distance(b) / step).ceil().clamp(1.0, 1e6) as usize;
            samples.extend((0..k).map(|t| a.lerp(b, t as f64 / k as f64)));
        }
    }
    let reach = 8.0 * chain;
    let grid = SortedGrid::new(&samples, reach);
    let (mut sum, mut count) = (0.0, 0usize);
    for (p, _) in sub.iter().zip(taken).filter(|x| *x.1) {
        let mut best = f64::INFINITY;
        grid.for_each_within(*p, reach, |_, d2| best = best.min(d2));
        if best.is_finite() {
            sum += best;
            count += 1;
        }
    }
    let rms = if count > 0 {
        (sum / count as f64).sqrt()
    } else {
        0.0
    };
    BandTube {
        samples: grid,
        radius: (TUBE_SPREADS * rms + step).min(reach),
    }
}

/// Chain radii [`split_closed_parts`] tries, from `fine` down by √2 each
/// (to half of it, about three along-curve spacings): two curves closer
/// than `fine` are apart at a smaller radius while each one's own samples
/// still chain at it.
pub const PART_SCALES: usize = 3;

/// The pieces of `sub` at chain radius `chain` that are closed curves of
/// their own ([`split_closed_parts`]): their loops go to `found`, and the
/// indices of their points are returned.
fn closed_parts_at(
    sub: &[DVec2],
    heights: Option<&[f64]>,
    chain: f64,
    params: &ExtractParams,
    found: &mut RawOutline,
) -> Vec<usize> {
    let (labels, k) = components::components(sub, chain);
    let mut taken = Vec::new();
    if k < 2 {
        return taken;
    }
    let mut size = vec![0usize; k];
    for &l in &labels {
        size[l as usize] += 1;
    }
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); k];
    for (j, &l) in labels.iter().enumerate() {
        if size[l as usize] >= small::MIN_SAMPLES {
            members[l as usize].push(j);
        }
    }
    if members.iter().filter(|m| !m.is_empty()).count() < 2 {
        return taken;
    }
    for idx in members.iter().filter(|m| !m.is_empty()) {
        let pp: Vec<DVec2> = idx.iter().map(|&j| sub[j]).collect();
        // hollow at the chain scale, the cheap test first: a closed chain
        // encloses its inside (an open arc, or a noisy band, only the odd
        // cell between its points)
        let (occupied, inside) = components::enclosed_cells(&pp, chain);
        if (inside as f64) < params.hollow_fraction * (inside + occupied) as f64 {
            continue;
        }
        let ph: Option<Vec<f64>> = heights.map(|h| idx.iter().map(|&j| h[j]).collect());
        let r = extract_raw(&pp, ph.as_deref(), params, false);
        if r.loops.is_empty() || r.loops.iter().any(|l| !l.closed || !l.gaps.is_empty()) {
            continue;
        }
        // on measured points: every stretch of every loop within `chain`
        // of one of the piece's points
        let grid = SortedGrid::new(&pp, chain);
        if !r.loops.iter().all(|l| supported(&l.points, &grid, chain)) {
            continue;
        }
        // hollow: the outline's area against the points' thinning cells
        let area = r
            .loops
            .iter()
            .map(|l| hull::signed_area(&l.points).abs())
            .fold(0.0, f64::max);
        let cell = chain / small::FINE_SCALE;
        let material = components::thin(&pp, cell).points.len() as f64 * cell * cell;
        let hollow = area - material >= params.hollow_fraction * area;
        if !hollow {
            continue;
        }
        found.loops.extend(r.loops);
        found.outlier_points += r.outlier_points;
        found.notes.extend(r.notes);
        taken.extend_from_slice(idx);
    }
    taken
}

/// True when every point of the closed polygon `poly` (tested every `r/2`
/// along its edges) has one of `grid`'s points within `r`.
fn supported(poly: &[DVec2], grid: &SortedGrid, r: f64) -> bool {
    let n = poly.len();
    (0..n).all(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let steps = (a.distance(b) / (0.5 * r)).ceil().clamp(1.0, 1e6) as usize;
        (0..steps).all(|k| {
            let q = a.lerp(b, k as f64 / steps as f64);
            let mut hit = false;
            grid.for_each_within(q, r, |_, _| hit = true);
            hit
        })
    })
}

/// The small closed loops ([`small`]) among the components of `pts` at the
/// sampling scale `fine`, refined, and which points remain (`None`: all).
fn split_small_loops(
    pts: &[DVec2],
    fine: f64,
    eps: f64,
    params: &ExtractParams,
) -> (Vec<RawLoop>, Option<Vec<bool>>) {
    let mut found = Vec::new();
    if fine.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return (found, None);
    }
    let (labels, count) = components::components(pts, fine);
    if count < 2 {
        return (found, None);
    }
    let mut lo = vec![DVec2::splat(f64::INFINITY); count];
    let mut hi = vec![DVec2::splat(f64::NEG_INFINITY); count];
    let mut size = vec![0usize; count];
    for (&l, &p) in labels.iter().zip(pts) {
        let l = l as usize;
        lo[l] = lo[l].min(p);
        hi[l] = hi[l].max(p);
        size[l] += 1;
    }
    let candidate: Vec<bool> = (0..count)
        .map(|c| size[c] >= small::MIN_SAMPLES && lo[c].distance(hi[c]) < SMALL_EXTENT * eps)
        .collect();
    if !candidate.iter().any(|&b| b) {
        return (found, None);
    }
    let comp_of = |i: usize| labels[i] as usize;
    let mut taken = vec![false; count];
    for (c, l) in small_loops_among(pts, comp_of, &candidate, fine, eps, params) {
        found.push(l);
        taken[c] = true;
    }
    if found.is_empty() {
        return (found, None);
    }
    (
        found,
        Some(labels.iter().map(|&l| !taken[l as usize]).collect()),
    )
}

/// The small closed loops among the `candidate` components of `pts`
/// (`comp_of(i)`: point i's component), each tested at its
/// [`witnessed_chain`]: (component, loop) for those that are one.
fn small_loops_among(
    pts: &[DVec2],
    comp_of: impl Fn(usize) -> usize,
    candidate: &[bool],
    fine: f64,
    eps: f64,
    params: &ExtractParams,
) -> Vec<(usize, RawLoop)> {
    let mut members: Vec<Vec<DVec2>> = vec![Vec::new(); candidate.len()];
    for (i, &p) in pts.iter().enumerate() {
        let c = comp_of(i);
        if candidate[c] {
            members[c].push(p);
        }
    }
    let mut found = Vec::new();
    for (c, m) in members.iter().enumerate() {
        if !candidate[c] {
            continue;
        }
        let Some(chain) = witnessed_chain(pts, |i| comp_of(i) != c, m.len(), fine, params) else {
            continue;
        };
        if let Some(l) = small_raw_loop(m, chain, eps, params) {
            found.push((
                c,
                RawLoop {
                    support: m.len(),
                    ..l
                },
            ));
        }
    }
    found
}

/// The chain radius a small-loop candidate of `size` of the slice's
/// `pts` is tested at ([`small::WITNESS_SHARE`]): `fine` (from the whole
/// slice's median spacing) while the candidate is a minority; else
/// [`small::FINE_SCALE`] × the median spacing of the other points
/// (`other(i)`), or `None` when fewer than [`small::MIN_SAMPLES`] of them
/// measure one.
fn witnessed_chain(
    pts: &[DVec2],
    other: impl Fn(usize) -> bool,
    size: usize,
    fine: f64,
    params: &ExtractParams,
) -> Option<f64> {
    if (size as f64) < small::WITNESS_SHARE * pts.len() as f64 {
        return Some(fine);
    }
    let rest: Vec<DVec2> = (0..pts.len())
        .filter(|&i| other(i))
        .map(|i| pts[i])
        .collect();
    if rest.len() < small::MIN_SAMPLES {
        return None;
    }
    let s = epsilon::estimate(&rest, params.knn, params.eps_factor)?;
    Some(s.median_knn * small::FINE_SCALE)
}

/// The refined loop of [`small::small_loop`] through `points`, at the
/// loop's own scale when it is smaller than ε.
fn small_raw_loop(
    points: &[DVec2],
    chain: f64,
    eps: f64,
    params: &ExtractParams,
) -> Option<RawLoop> {
    let sl = small::small_loop(points, chain)?;
    let scale = eps.min(sl.radius);
    let s = refine::resample(&sl.polygon, params.sample_step * scale, true);
    finish_loop(&s, true, scale, params)
}

/// The converged feature polyline of `fp` over the piece's points `mpts`,
/// with every edge longer than `bin` followed along the outside of its
/// region: per `bin`-wide stretch of the edge, the region's point nearest to
/// the edge, in order. The hull edges of a convex region run through a few
/// extreme noise points; the refinement's centring starts better from the
/// band's outer rim (which is what a rim walk gives), and this costs one pass
/// over the points instead of a triangulation.
fn hug(mpts: &[DVec2], fp: &paper::FeaturePolyline, bin: f64) -> Vec<DVec2> {
    let v = &fp.vertices;
    let m = v.len();
    // per edge: (bin, distance, point index) candidates
    let mut best: Vec<Vec<(usize, f64, usize)>> = vec![Vec::new(); m];
    for (i, &l) in fp.labels.iter().enumerate() {
        let l = l as usize;
        if l >= m {
            continue;
        }
        let (a, b) = (mpts[v[l]], mpts[v[(l + 1) % m]]);
        let len = a.distance(b);
        if len <= 2.0 * bin {
            continue;
        }
        let dir = (b - a) / len;
        let t = (mpts[i] - a).dot(dir);
        if t <= 0.0 || t >= len {
            continue;
        }
        let k = (t / bin) as usize;
        let d = dir.perp_dot(mpts[i] - a).abs();
        best[l].push((k, d, i));
    }
    let mut out = Vec::with_capacity(m);
    for (e, cands) in best.iter_mut().enumerate() {
        out.push(mpts[v[e]]);
        cands.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then(x.2.cmp(&y.2)));
        let mut last = usize::MAX;
        for &(k, _, i) in cands.iter() {
            if k != last {
                out.push(mpts[i]);
                last = k;
            }
        }
    }
    out
}

/// The closed polygon `poly` started at the middle of its longest edge: the
/// feature polyline's vertices are its corners (hull vertices first of
/// all), and the refinement recovers a corner worse when the loop starts
/// exactly on it (measured: a square's side then keeps a 0.03 ε wiggle).
fn start_mid_edge(mut poly: Vec<DVec2>) -> Vec<DVec2> {
    let n = poly.len();
    let longest = (0..n).max_by(|&a, &b| {
        let la = poly[a].distance_squared(poly[(a + 1) % n]);
        let lb = poly[b].distance_squared(poly[(b + 1) % n]);
        la.total_cmp(&lb).then(b.cmp(&a))
    });
    if let Some(i) = longest {
        let mid = (poly[i] + poly[(i + 1) % n]) * 0.5;
        poly.rotate_left(i + 1);
        poly.push(mid);
        poly.rotate_right(1);
    }
    poly
}

/// An open band of wall points (`mpts`, component `comp`, with its ε-graph `g`): traced end
/// to end along neighbour paths, then refined; `true` with a closed loop
/// when the band is two skins of one thin rib ([`skins`]). Unlike
/// [`ring_loops`] it adds no "cannot separate" note for some evidence of
/// two skins: an open band is often a stretch of a profile line's stripes
/// or a fragment, whose cross-profile shows two ridges without a second
/// wall (measured: the note appeared on most slices of a profile-line gear
/// whose loops were right).
fn open_band(
    mpts: &[DVec2],
    g: &regions::EpsGraph,
    raw: &refine::Sorted,
    comp: u32,
    eps: f64,
    params: &ExtractParams,
) -> Option<(RawLoop, bool)> {
    let path = regions::farthest_pair_path(g, 0);
    let line: Vec<DVec2> = path.iter().map(|&i| mpts[i]).collect();
    let s = centred_samples(&line, false, raw, eps, params)?;
    // an open band with two skins is the section of a thin rib: one
    // closed loop around it, out along the right skin and back along the
    // left one
    if let skins::Split::Two { mut right, left } = skins::split(&s, raw, Some(comp), eps, false) {
        right.extend(left.iter().rev());
        return finish_loop(&right, true, eps, params).map(|l| (l, true));
    }
    finish_loop(&s, false, eps, params).map(|l| (l, false))
}

/// The note of a band whose two skins some samples show but too few to
/// split it ([`skins::Split::Unresolved`]); once per slice.
fn push_unresolved(notes: &mut Vec<String>, share: f64) {
    let note = format!(
        "walls closer than the data can separate: two skins seen along {:.0} % of a band (cannot separate)",
        100.0 * share
    );
    if !notes.contains(&note) {
        notes.push(note);
    }
}

/// The loops of a closed ring band of wall points (`poly` along it,
/// material on its left; raw points of component `comp`, `support` of
/// them): one centred loop, or two when the band's cross-profile shows two
/// skins ([`skins`]), the outer one carrying the support and the hole
/// none; a band with some but too little evidence of two skins adds a
/// "cannot separate" note.
#[allow(clippy::too_many_arguments)]
fn ring_loops(
    poly: &[DVec2],
    raw: &refine::Sorted,
    comp: u32,
    support: usize,
    eps: f64,
    params: &ExtractParams,
    notes: &mut Vec<String>,
) -> Vec<RawLoop> {
    let Some(s) = centred_samples(poly, true, raw, eps, params) else {
        return Vec::new();
    };
    match skins::split(&s, raw, Some(comp), eps, true) {
        skins::Split::Two { right, mut left } => {
            // the right skin keeps the band's orientation; the left one
            // has the material on its right, so it runs the other way
            left.reverse();
            [(right, support), (left, 0)]
                .iter()
                .filter_map(|(s, support)| {
                    finish_loop(s, true, eps, params).map(|l| RawLoop {
                        support: *support,
                        ..l
                    })
                })
                .collect()
        }
        split => {
            if let skins::Split::Unresolved(share) = split {
                push_unresolved(notes, share);
            }
            finish_loop(&s, true, eps, params)
                .map(|l| RawLoop { support, ..l })
                .into_iter()
                .collect()
        }
    }
}

/// Refines one boundary polyline (material on its left when closed) into
/// feature points with corner flags.
fn boundary_loop(
    poly: &[DVec2],
    closed: bool,
    raw: &refine::Sorted,
    eps: f64,
    params: &ExtractParams,
) -> Option<RawLoop> {
    let s = centred_samples(poly, closed, raw, eps, params)?;
    finish_loop(&s, closed, eps, params)
}

/// `poly` resampled at the sample step and centred in its band of raw
/// points.
fn centred_samples(
    poly: &[DVec2],
    closed: bool,
    raw: &refine::Sorted,
    eps: f64,
    params: &ExtractParams,
) -> Option<Vec<DVec2>> {
    let step = params.sample_step * eps;
    let mut s = refine::resample(poly, step, closed);
    if s.len() < 4 {
        return None;
    }
    let fixed = vec![false; s.len()];
    refine::centre_sorted(
        &mut s,
        raw,
        params.centre_radius * eps,
        params.bandwidth * eps,
        closed,
        &fixed,
    );
    Some(s)
}

/// Corners, smoothing and simplification of centred samples `s`.
fn finish_loop(s: &[DVec2], closed: bool, eps: f64, params: &ExtractParams) -> Option<RawLoop> {
    let step = params.sample_step * eps;
    let (s, flags) =
        refine::find_corners(s, step, eps, params.corner_angle_deg.to_radians(), closed);
    let s = refine::smooth(&s, &flags, params.smooth, closed);
    let (s, flags) = refine::collapse_straight_runs(&s, &flags, params.straight_tol * eps, closed);
    let (points, mut corners) = refine::simplify(&s, &flags, params.simplify * eps, closed);
    if points.len() < 3 {
        return None;
    }
    refine::mark_straight_runs(&points, &mut corners, params.straight * eps, closed);
    let (points, corners) =
        refine::split_long_straights(&points, &corners, params.straight * eps, closed);
    Some(RawLoop {
        points,
        corners,
        closed,
        gaps: Vec::new(),
        support: 0,
    })
}

#[cfg(test)]
mod tests;
