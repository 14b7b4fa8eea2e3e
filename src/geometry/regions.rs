//! Shortest neighbour paths (Dijkstra on the ε-graph) and the paper's
//! partition of a piece into one region per hull edge.
//!
//! Paper Def. 3–5: the *initial seed* of the region of hull edge
//! `(p_i, p_{i+1})` is the shortest neighbour path from `p_i` to `p_{i+1}`;
//! every point belongs to the region whose seed it reaches first *along
//! neighbour paths* — a multi-source Dijkstra from all seeds at once.
//! Straight-line nearness would be wrong across a thin wall (Fig. 5): the
//! far side of the wall is near in the plane but far along the graph.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::DVec2;

use super::grid::SortedGrid;

/// The ε-graph of a point set in compressed-row form.
#[derive(Debug, Clone)]
pub struct EpsGraph {
    start: Vec<u32>,
    adj: Vec<(u32, f32)>,
}

impl EpsGraph {
    /// Neighbours (index, distance) of point `i`.
    pub fn neighbours(&self, i: usize) -> &[(u32, f32)] {
        &self.adj[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }

    /// True for the graph of no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Builds the ε-graph: an edge between every pair at most `eps` apart.
pub fn eps_graph(points: &[DVec2], eps: f64) -> EpsGraph {
    let grid = SortedGrid::new(points, eps);
    let mut start = Vec::with_capacity(points.len() + 1);
    let mut adj = Vec::new();
    start.push(0u32);
    for (i, &p) in points.iter().enumerate() {
        grid.for_each_within(p, eps, |j, d2| {
            if j != i {
                adj.push((j as u32, d2.sqrt() as f32));
            }
        });
        start.push(adj.len() as u32);
    }
    EpsGraph { start, adj }
}

/// Result of a (multi-source) Dijkstra run.
#[derive(Debug, Clone)]
pub struct Paths {
    /// Path length from the nearest source (`INFINITY`: unreachable).
    pub dist: Vec<f64>,
    /// Label of the nearest source (`u32::MAX`: unreachable).
    pub label: Vec<u32>,
    /// Predecessor on the shortest path (`u32::MAX` at sources).
    pub pred: Vec<u32>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Key(f64);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// Multi-source Dijkstra: `sources` are (vertex, label) pairs.
pub fn dijkstra(g: &EpsGraph, sources: &[(usize, u32)]) -> Paths {
    let n = g.len();
    let mut p = Paths {
        dist: vec![f64::INFINITY; n],
        label: vec![u32::MAX; n],
        pred: vec![u32::MAX; n],
    };
    let mut heap = BinaryHeap::new();
    for &(s, l) in sources {
        if s < n && p.dist[s] > 0.0 {
            p.dist[s] = 0.0;
            p.label[s] = l;
            heap.push(Reverse((Key(0.0), s)));
        }
    }
    while let Some(Reverse((Key(d), u))) = heap.pop() {
        if d > p.dist[u] {
            continue;
        }
        for &(v, w) in g.neighbours(u) {
            let v = v as usize;
            let nd = d + w as f64;
            if nd < p.dist[v] {
                p.dist[v] = nd;
                p.label[v] = p.label[u];
                p.pred[v] = u as u32;
                heap.push(Reverse((Key(nd), v)));
            }
        }
    }
    p
}

/// The vertices from the source to `to` along `paths` (source first).
pub fn path_to(paths: &Paths, to: usize) -> Vec<usize> {
    let mut out = vec![to];
    let mut v = to;
    while paths.pred[v] != u32::MAX {
        v = paths.pred[v] as usize;
        out.push(v);
        if out.len() > paths.pred.len() {
            break;
        }
    }
    out.reverse();
    out
}

/// Shortest neighbour path from `a` to `b`, or `None` if not connected.
pub fn shortest_path(g: &EpsGraph, a: usize, b: usize) -> Option<Vec<usize>> {
    PathSearch::new(g.len()).path(g, a, b)
}

/// Reusable single-pair Dijkstra that stops when it reaches its target and
/// resets only the vertices it touched, so that many short searches on one
/// large graph (one per polyline edge) cost what they explore, not `n` each.
#[derive(Debug, Clone)]
pub struct PathSearch {
    dist: Vec<f64>,
    pred: Vec<u32>,
    touched: Vec<u32>,
    heap: BinaryHeap<Reverse<(Key, usize)>>,
}

impl PathSearch {
    /// A search over graphs of `n` vertices.
    pub fn new(n: usize) -> Self {
        PathSearch {
            dist: vec![f64::INFINITY; n],
            pred: vec![u32::MAX; n],
            touched: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    /// Shortest neighbour path from `a` to `b` (both ends included), or
    /// `None` if they are not connected (or out of range).
    pub fn path(&mut self, g: &EpsGraph, a: usize, b: usize) -> Option<Vec<usize>> {
        let n = g.len().min(self.dist.len());
        if a >= n || b >= n {
            return None;
        }
        for &v in &self.touched {
            self.dist[v as usize] = f64::INFINITY;
            self.pred[v as usize] = u32::MAX;
        }
        self.touched.clear();
        self.heap.clear();
        self.dist[a] = 0.0;
        self.touched.push(a as u32);
        self.heap.push(Reverse((Key(0.0), a)));
        let mut found = false;
        while let Some(Reverse((Key(d), u))) = self.heap.pop() {
            if d > self.dist[u] {
                continue;
            }
            if u == b {
                found = true;
                break;
            }
            for &(v, w) in g.neighbours(u) {
                let v = v as usize;
                let nd = d + w as f64;
                if nd < self.dist[v] {
                    if self.dist[v].is_infinite() {
                        self.touched.push(v as u32);
                    }
                    self.dist[v] = nd;
                    self.pred[v] = u as u32;
                    self.heap.push(Reverse((Key(nd), v)));
                }
            }
        }
        if !found {
            return None;
        }
        let mut out = vec![b];
        let mut v = b;
        while v != a && self.pred[v] != u32::MAX && out.len() <= n {
            v = self.pred[v] as usize;
            out.push(v);
        }
        out.reverse();
        Some(out)
    }
}

/// The two ends of an open piece and the shortest path between them:
/// double sweep (farthest vertex from `start`, then farthest from that).
pub fn farthest_pair_path(g: &EpsGraph, start: usize) -> Vec<usize> {
    let far = |p: &Paths| {
        (0..p.dist.len())
            .filter(|&i| p.dist[i].is_finite())
            .max_by(|&a, &b| p.dist[a].total_cmp(&p.dist[b]))
            .unwrap_or(start)
    };
    let p0 = dijkstra(g, &[(start, 0)]);
    let a = far(&p0);
    let p1 = dijkstra(g, &[(a, 0)]);
    let b = far(&p1);
    path_to(&p1, b)
}

/// The paper's regions: for hull vertices `hull` (indices, in order; any
/// closed feature polyline works), the region of every point is the edge
/// `i` (from `hull[i]` to `hull[i+1]`) whose initial seed it reaches first
/// along neighbour paths.
/// Points not connected to any seed get `u32::MAX`.
pub fn partition_by_hull_edges(g: &EpsGraph, hull: &[usize]) -> Vec<u32> {
    let m = hull.len();
    let mut sources = Vec::new();
    let mut search = PathSearch::new(g.len());
    for i in 0..m {
        if let Some(seed) = search.path(g, hull[i], hull[(i + 1) % m]) {
            // the end vertex belongs to the next edge's seed as its start
            for &v in &seed[..seed.len().saturating_sub(1).max(1)] {
                sources.push((v, i as u32));
            }
        }
    }
    dijkstra(g, &sources).label
}

/// Mean distance of each region's points to its hull edge; a region is
/// concave when that exceeds `tol` (paper §4, step 3).
pub fn concave_regions(points: &[DVec2], hull: &[usize], labels: &[u32], tol: f64) -> Vec<bool> {
    region_distances(points, hull, labels)
        .iter()
        .map(|d| d.count > 0 && d.mean > tol)
        .collect()
}

/// How far one region's points lie from its edge of the feature polyline.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RegionDistance {
    /// Points in the region.
    pub count: usize,
    /// Mean distance to the edge (the paper's concavity measure).
    pub mean: f64,
    /// Largest distance to the edge.
    pub max: f64,
}

/// Mean and largest distance of each region's points (`labels`, as from
/// [`partition_by_hull_edges`]) to its edge `poly[i] → poly[i+1]`.
pub fn region_distances(points: &[DVec2], poly: &[usize], labels: &[u32]) -> Vec<RegionDistance> {
    let m = poly.len();
    let mut out = vec![RegionDistance::default(); m];
    for (i, &l) in labels.iter().enumerate() {
        let l = l as usize;
        if l < m {
            let a = points[poly[l]];
            let b = points[poly[(l + 1) % m]];
            let ab = b - a;
            let t = ((points[i] - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
            let d = points[i].distance(a + ab * t);
            let r = &mut out[l];
            r.count += 1;
            r.mean += d;
            r.max = r.max.max(d);
        }
    }
    for r in &mut out {
        if r.count > 0 {
            r.mean /= r.count as f64;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::hull::convex_hull;
    use super::*;

    /// A "U" of points: two prongs 1 apart, joined at the bottom.
    fn u_shape() -> Vec<DVec2> {
        let mut v = Vec::new();
        for i in 0..=100 {
            v.push(DVec2::new(0.0, i as f64 * 0.1)); // left prong, x = 0
            v.push(DVec2::new(1.0, i as f64 * 0.1)); // right prong, x = 1
        }
        for i in 1..10 {
            v.push(DVec2::new(i as f64 * 0.1, 0.0)); // bottom
        }
        v
    }

    #[test]
    fn path_goes_around_the_gap() {
        let pts = u_shape();
        let g = eps_graph(&pts, 0.15);
        // top of left prong (index 200) to top of right prong (201)
        let path = shortest_path(&g, 200, 201).unwrap();
        let len: f64 = path.windows(2).map(|w| pts[w[0]].distance(pts[w[1]])).sum();
        assert!((len - 21.0).abs() < 0.5, "{len}");
    }

    #[test]
    fn thin_wall_points_go_to_their_own_side() {
        // Fig. 5: the right prong's top is 1 from the left prong in the
        // plane but 21 along the graph
        let pts = u_shape();
        let g = eps_graph(&pts, 0.15);
        let p = dijkstra(&g, &[(200, 0), (201, 1)]);
        for i in 0..=100 {
            if i > 5 {
                assert_eq!(p.label[2 * i], 0, "left prong point {i}");
                assert_eq!(p.label[2 * i + 1], 1, "right prong point {i}");
            }
        }
        let ends = farthest_pair_path(&g, 50);
        let (a, b) = (ends[0], *ends.last().unwrap());
        assert!([a, b].contains(&200) && [a, b].contains(&201), "{a} {b}");
    }

    #[test]
    fn hull_regions_find_the_notch() {
        let pts = u_shape();
        let g = eps_graph(&pts, 0.15);
        let hull = convex_hull(&pts);
        let labels = partition_by_hull_edges(&g, &hull);
        assert!(labels.iter().all(|&l| (l as usize) < hull.len()));
        let concave = concave_regions(&pts, &hull, &labels, 0.05);
        // exactly one hull edge (across the top of the U) spans the notch
        assert_eq!(concave.iter().filter(|c| **c).count(), 1, "{concave:?}");
    }
}
