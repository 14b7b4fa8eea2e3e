//! The paper's feature-point iteration (§4, Algorithm 1) for one connected
//! piece of a slice.
//!
//! 1. The vertices of the convex hull ([`super::hull`]) are the first
//!    feature points, counter-clockwise.
//! 2. Every point joins the region of the polyline edge whose *initial
//!    seed* — the shortest neighbour path between the edge's two ends — it
//!    reaches first along neighbour paths
//!    ([`regions::partition_by_hull_edges`], Dijkstra on the ε-graph, so a
//!    point across a thin wall is not taken by the wrong side, Fig. 5).
//! 3. A region with a point farther than the tolerance `e` from its edge is
//!    concave ([`regions::region_distances`]; the paper's test is the mean
//!    distance, [`regions::concave_regions`], which misses a notch in a long
//!    edge: the edge's many near points outvote the notch's few far ones —
//!    "every region lies within tolerance" needs the largest distance).
//!    **Only concave regions are
//!    triangulated**: the Delaunay triangulation (`spade`) of the region's
//!    points gives its largest empty circles (circumcentres = Voronoi
//!    vertices, corners = contact points). The paper's exclusion rules:
//!    *too near* — a circle whose triangle has all three edges ≤ ε lies
//!    inside the sampled material and is dropped; *wrong side* and *too
//!    far* — only circles of the empty region that opens onto the edge are
//!    used (not holes inside the material, and nothing beyond the edge);
//!    *near-duplicates* — each contact point is used once. The contact
//!    points of the kept circles, in order along the rim of that empty
//!    region from the edge's start to its end ([`voronoi::rim_walks`] on the
//!    region alone), are inserted between the edge's ends.
//! 4. Repeat. **Termination**: stop when no region is concave (converged);
//!    or when every concave region's edge is at most ε long (its ends are
//!    neighbours: no empty circle of the sampling scale fits between them),
//!    or a round inserts nothing, or after `max_rounds` rounds — then the
//!    result says `converged: false`. Because a pocket's whole rim is
//!    inserted in one round, a piece whose points all lie along its
//!    boundary converges after one carving round and one checking round;
//!    a piece that does not converge has points far from its outer
//!    boundary everywhere — a filled patch (an area-like slice), whose holes
//!    the outer iteration cannot reach; [`super::extract_outline`] gives
//!    such pieces to the whole-piece triangulation instead.
//!
//! The converged polyline is the rolling-ball (α-shape, α = ε/2) boundary
//! of the piece's outside, the fixed point the paper's iteration tends to.

use glam::DVec2;

use super::hull::convex_hull;
use super::regions::{self, EpsGraph};
use super::voronoi;

/// Partition rounds the extraction allows one piece (one carving round and
/// one checking round suffice for pieces that converge; see the module doc).
pub const MAX_ROUNDS: usize = 4;

/// The result of the iteration on one piece.
#[derive(Debug, Clone, PartialEq)]
pub struct FeaturePolyline {
    /// Feature points (indices into the piece's points), counter-clockwise:
    /// the material is on the left of every edge.
    pub vertices: Vec<usize>,
    /// Partition rounds run (the last one only checks).
    pub rounds: usize,
    /// Points triangulated over all rounds (0 when every region was convex).
    pub triangulated_points: usize,
    /// Regions still concave at the end (0 when converged).
    pub concave_regions: usize,
    /// True when every region lies within the tolerance of its edge.
    pub converged: bool,
    /// The region (edge index into `vertices`) of every point, from the
    /// last round (`u32::MAX`: not connected to any seed).
    pub labels: Vec<u32>,
}

/// Runs the iteration on one connected piece: `points` with their ε-graph
/// `graph` (neighbours at most `eps` apart), tolerance `tol` on the
/// distance of a region's points to its edge, at most `max_rounds`
/// partition rounds.
/// `None` when the points are collinear or fewer than 3.
pub fn feature_polyline(
    points: &[DVec2],
    graph: &EpsGraph,
    eps: f64,
    tol: f64,
    max_rounds: usize,
) -> Option<FeaturePolyline> {
    feature_polyline_from(points, graph, convex_hull(points), eps, tol, max_rounds)
}

/// [`feature_polyline`] from an already computed convex hull `hull` of
/// `points` (counter-clockwise indices, as [`convex_hull`] gives them).
pub fn feature_polyline_from(
    points: &[DVec2],
    graph: &EpsGraph,
    hull: Vec<usize>,
    eps: f64,
    tol: f64,
    max_rounds: usize,
) -> Option<FeaturePolyline> {
    let mut poly = hull;
    if poly.len() < 3 || graph.len() != points.len() {
        return None;
    }
    let mut result = FeaturePolyline {
        vertices: Vec::new(),
        rounds: 0,
        triangulated_points: 0,
        concave_regions: 0,
        converged: false,
        labels: Vec::new(),
    };
    for _ in 0..max_rounds.max(1) {
        result.rounds += 1;
        let m = poly.len();
        let (labels, concave) = partition(points, graph, &poly, tol);
        result.concave_regions = concave.iter().filter(|c| **c).count();
        let carve: Vec<bool> = (0..m)
            .map(|i| concave[i] && points[poly[i]].distance(points[poly[(i + 1) % m]]) > eps)
            .collect();
        if !carve.iter().any(|c| *c) {
            result.labels = labels;
            break;
        }
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); m];
        for (i, &l) in labels.iter().enumerate() {
            if let Some(list) = members.get_mut(l as usize) {
                if carve[l as usize] {
                    list.push(i);
                }
            }
        }
        let mut next = Vec::with_capacity(m);
        for i in 0..m {
            next.push(poly[i]);
            if carve[i] {
                let (a, b) = (poly[i], poly[(i + 1) % m]);
                result.triangulated_points += members[i].len() + 2;
                next.extend(pocket_rim(points, &members[i], a, b, eps));
            }
        }
        if next.len() == poly.len() {
            result.labels = labels;
            break;
        }
        poly = next;
    }
    if result.labels.len() != points.len() {
        // the rounds ran out right after a carving round
        let (labels, concave) = partition(points, graph, &poly, tol);
        result.labels = labels;
        result.concave_regions = concave.iter().filter(|c| **c).count();
    }
    result.converged = result.concave_regions == 0;
    result.vertices = poly;
    Some(result)
}

/// One partition round: the region of every point (as
/// [`regions::partition_by_hull_edges`] gives it) for the closed polyline
/// `poly`, and per edge whether its region is concave (a point farther than
/// `tol` from the edge).
fn partition(
    points: &[DVec2],
    graph: &EpsGraph,
    poly: &[usize],
    tol: f64,
) -> (Vec<u32>, Vec<bool>) {
    let labels = regions::partition_by_hull_edges(graph, poly);
    let concave = regions::region_distances(points, poly, &labels)
        .iter()
        .map(|d| d.count > 0 && d.max > tol)
        .collect();
    (labels, concave)
}

/// The contact points, in order from `a` to `b` (both left out), of the
/// empty circles of the region `members` (indices into `points`) that open
/// onto the feature edge `a → b`: the counter-clockwise rim of the region's
/// material from `a` to `b` at scale `eps`. Empty when `a` or `b` is not on
/// that rim (an isolated end) or the region cannot be triangulated.
fn pocket_rim(points: &[DVec2], members: &[usize], a: usize, b: usize, eps: f64) -> Vec<usize> {
    let mut ids: Vec<usize> = Vec::with_capacity(members.len() + 2);
    ids.push(a);
    ids.push(b);
    ids.extend(members.iter().copied().filter(|&i| i != a && i != b));
    let local: Vec<DVec2> = ids.iter().map(|&i| points[i]).collect();
    let Some(walks) = voronoi::rim_walks(&local, eps) else {
        return Vec::new();
    };
    // the rim of the outside (region 0) that passes through both ends,
    // reversed to counter-clockwise (material on the left)
    for w in walks.iter().filter(|w| w.region == 0) {
        let ccw: Vec<u32> = w.vertices.iter().rev().copied().collect();
        let Some(start) = ccw.iter().position(|&v| v == 0) else {
            continue;
        };
        let n = ccw.len();
        let mut rim = Vec::new();
        let mut reached = false;
        for k in 1..n {
            let v = ccw[(start + k) % n];
            if v == 1 {
                reached = true;
                break;
            }
            if v != 0 {
                rim.push(ids[v as usize]);
            }
        }
        if reached {
            return rim;
        }
    }
    Vec::new()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::regions::eps_graph;

    /// Points every `step` along the closed polygon `poly`.
    fn along(poly: &[DVec2], step: f64) -> Vec<DVec2> {
        let mut out = Vec::new();
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let n = (a.distance(b) / step).ceil().max(1.0) as usize;
            for k in 0..n {
                out.push(a + (b - a) * (k as f64 / n as f64));
            }
        }
        out
    }

    fn dist_to_polyline(p: DVec2, poly: &[DVec2]) -> f64 {
        (0..poly.len())
            .map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                let ab = b - a;
                let t = ((p - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
                p.distance(a + ab * t)
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn convex_piece_costs_no_triangulation() {
        let poly: Vec<DVec2> = (0..7)
            .map(|i| {
                let a = i as f64 / 7.0 * std::f64::consts::TAU + 0.3;
                DVec2::new(10.0 * a.cos(), 7.0 * a.sin())
            })
            .collect();
        let pts = along(&poly, 0.1);
        let g = eps_graph(&pts, 0.3);
        let r = feature_polyline(&pts, &g, 0.3, 0.1, 8).unwrap();
        assert!(r.converged);
        assert_eq!(r.triangulated_points, 0);
        assert_eq!(r.rounds, 1);
        // the seven corners (and points on the edges that rounding puts a
        // hair outside them)
        let fp: Vec<DVec2> = r.vertices.iter().map(|&i| pts[i]).collect();
        for c in &poly {
            assert!(fp.iter().any(|p| p.distance(*c) < 1e-9), "{c}");
        }
    }

    #[test]
    fn a_notch_is_carved_in_one_round_and_checked_in_the_next() {
        // a 10 x 6 rectangle with a 2-wide, 4-deep slot from the top
        let poly = [
            DVec2::new(0.0, 0.0),
            DVec2::new(10.0, 0.0),
            DVec2::new(10.0, 6.0),
            DVec2::new(6.0, 6.0),
            DVec2::new(6.0, 2.0),
            DVec2::new(4.0, 2.0),
            DVec2::new(4.0, 6.0),
            DVec2::new(0.0, 6.0),
        ];
        let pts = along(&poly, 0.1);
        let eps = 0.35;
        let g = eps_graph(&pts, eps);
        // the tolerance must exceed what the rolling ball of radius ε/2 cuts
        // off an inner corner (0.4 ε)
        let r = feature_polyline(&pts, &g, eps, 0.5 * eps, 8).unwrap();
        assert!(r.converged, "{r:?}");
        assert_eq!(r.rounds, 2);
        // only the region of the edge across the slot was triangulated
        assert!(r.triangulated_points > 0 && r.triangulated_points < pts.len() / 2);
        let fp: Vec<DVec2> = r.vertices.iter().map(|&i| pts[i]).collect();
        // every point lies on the feature polyline (the rolling ball of
        // radius ε/2 cuts the slot's two inner corners by 0.4 ε), and the
        // polyline reaches the slot's bottom corners
        let worst = pts
            .iter()
            .map(|&p| dist_to_polyline(p, &fp))
            .fold(0.0, f64::max);
        assert!(worst < 0.45 * eps, "{worst}");
        for c in [DVec2::new(6.0, 2.0), DVec2::new(4.0, 2.0)] {
            assert!(fp.iter().any(|p| p.distance(c) < 0.25), "{c}");
        }
        // counter-clockwise
        assert!(crate::geometry::hull::signed_area(&fp) > 0.0);
        assert!((crate::geometry::hull::signed_area(&fp) - 52.0).abs() < 0.1);
    }

    #[test]
    fn a_thin_wall_keeps_its_two_sides_apart() {
        // paper Fig. 5: a U (3 x 8, area 17) whose 1-wide slot leaves the
        // two prongs' inner walls 1 apart in the plane but 15 apart along
        // neighbour paths
        let poly = [
            DVec2::new(0.0, 0.0),
            DVec2::new(3.0, 0.0),
            DVec2::new(3.0, 8.0),
            DVec2::new(2.0, 8.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 8.0),
            DVec2::new(0.0, 8.0),
        ];
        let pts = along(&poly, 0.05);
        let eps = 0.2;
        let g = eps_graph(&pts, eps);
        // (the walk cuts the slot's inner corners by up to ε/2)
        let r = feature_polyline(&pts, &g, eps, 0.6 * eps, 8).unwrap();
        assert!(r.converged, "{r:?}");
        let fp: Vec<DVec2> = r.vertices.iter().map(|&i| pts[i]).collect();
        let area = crate::geometry::hull::signed_area(&fp);
        assert!((area - 17.0).abs() < 0.1, "{area} {r:?}");
    }

    #[test]
    fn a_filled_patch_does_not_converge() {
        let mut pts = Vec::new();
        for i in 0..=40 {
            for j in 0..=40 {
                pts.push(DVec2::new(
                    i as f64 * 0.25,
                    j as f64 * 0.25 + 0.001 * ((i * j) % 5) as f64,
                ));
            }
        }
        let g = eps_graph(&pts, 0.4);
        let r = feature_polyline(&pts, &g, 0.4, 0.3, 8).unwrap();
        assert!(!r.converged);
        assert!(r.concave_regions > 0);
    }

    #[test]
    fn degenerate_input_gives_none() {
        let line: Vec<DVec2> = (0..10).map(|i| DVec2::new(i as f64, 0.0)).collect();
        assert!(feature_polyline(&line, &eps_graph(&line, 1.5), 1.5, 0.1, 4).is_none());
        assert!(feature_polyline(&[], &eps_graph(&[], 1.0), 1.0, 0.1, 4).is_none());
    }
}
