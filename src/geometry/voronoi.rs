//! Largest empty circles from `spade`'s Delaunay triangulation: the empty
//! space around the points at scale ε, and the boundary walks it leaves.
//!
//! Every Delaunay triangle's circumcircle is empty of points; its
//! circumcentre is a Voronoi vertex and its three corners are the circle's
//! contact points (paper §4). The paper's exclusion rules become a
//! classification of those circles:
//!
//! * **too near** — a triangle whose edges are all ≤ ε is covered by the
//!   material (its empty circle is smaller than the sampling scale): it
//!   bounds nothing;
//! * **too far / duplicates** — adjacent empty circles that overlap through a
//!   gap wider than ε (a shared Delaunay edge longer than ε: a ball of
//!   diameter ε rolls from one to the other) belong to the same *empty
//!   region*; only the contact points on the region's rim are used, each
//!   once, in order along the rim;
//! * **wrong side** — which empty regions bound the section is decided per
//!   component by the caller (the hollow inside a thin wall band is the
//!   inside of the material, see `super::loops`).
//!
//! The rim of each empty region is walked along the Delaunay edges of
//! length ≤ ε, the empty region on the left. The result is the rolling-ball
//! (α-shape, α = ε/2) boundary that the paper's iteration converges to.

use glam::DVec2;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use super::components::UnionFind;

#[derive(Debug, Clone, Copy)]
struct Vert {
    p: Point2<f64>,
    idx: u32,
}

impl HasPosition for Vert {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.p
    }
}

/// One closed walk along the rim of an empty region, empty side on the left
/// (so the outer boundary of a piece runs clockwise, the rim of a hole in it
/// counter-clockwise).
#[derive(Debug, Clone, PartialEq)]
pub struct Walk {
    /// Indices into the input points, in order; the walk closes from the last
    /// back to the first.
    pub vertices: Vec<u32>,
    /// Signed shoelace area (negative: clockwise).
    pub area: f64,
    /// Length of the closed walk.
    pub length: f64,
    /// Empty region this walk bounds (`0` is the unbounded one).
    pub region: u32,
}

/// All rim walks of the empty regions of `points` at scale `eps`, or `None`
/// when the points cannot be triangulated (fewer than 3 distinct points, or
/// all collinear).
pub fn rim_walks(points: &[DVec2], eps: f64) -> Option<Vec<Walk>> {
    let verts: Vec<Vert> = points
        .iter()
        .enumerate()
        .map(|(i, p)| Vert {
            p: Point2::new(p.x, p.y),
            idx: i as u32,
        })
        .collect();
    let tri: DelaunayTriangulation<Vert> = DelaunayTriangulation::bulk_load(verts).ok()?;
    if tri.num_inner_faces() == 0 {
        return None;
    }
    let eps2 = eps * eps;
    let ne = tri.num_directed_edges();
    let mut kept = vec![false; ne];
    for e in tri.directed_edges() {
        let [a, b] = e.positions();
        let d2 = (a.x - b.x).powi(2) + (a.y - b.y).powi(2);
        kept[e.fix().index()] = d2 <= eps2;
    }
    // empty regions: faces joined through edges longer than ε
    let nf = tri.num_all_faces();
    let mut uf = UnionFind::new(nf);
    for e in tri.directed_edges() {
        if !kept[e.fix().index()] {
            uf.union(e.face().fix().index(), e.rev().face().fix().index());
        }
    }
    let outer_root = uf.find(tri.outer_face().fix().index());
    let mut visited = vec![false; ne];
    let mut walks = Vec::new();
    for start in tri.directed_edges() {
        let si = start.fix().index();
        if visited[si] || !kept[si] {
            continue;
        }
        // a triangle with all edges kept is material: it bounds nothing
        if let Some(face) = start.face().as_inner() {
            if face.adjacent_edges().iter().all(|e| kept[e.fix().index()]) {
                for e in face.adjacent_edges() {
                    visited[e.fix().index()] = true;
                }
                continue;
            }
        }
        let root = uf.find(start.face().fix().index());
        let mut vertices = Vec::new();
        let mut area2 = 0.0;
        let mut length = 0.0;
        let mut d = start;
        let mut guard = 0usize;
        loop {
            visited[d.fix().index()] = true;
            let [a, b] = d.positions();
            vertices.push(d.from().data().idx);
            area2 += a.x * b.y - b.x * a.y;
            length += ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt();
            let mut c = d.next();
            let mut spin = 0usize;
            while !kept[c.fix().index()] {
                c = c.rev().next();
                spin += 1;
                if spin > ne {
                    return None;
                }
            }
            d = c;
            guard += 1;
            if d.fix().index() == si || guard > ne {
                break;
            }
        }
        let region = if root == outer_root {
            0
        } else {
            root as u32 + 1
        };
        walks.push(Walk {
            vertices,
            area: 0.5 * area2,
            length,
            region,
        });
    }
    Some(walks)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(r: f64, n: usize) -> Vec<DVec2> {
        (0..n)
            .map(|i| {
                let a = i as f64 / n as f64 * std::f64::consts::TAU;
                DVec2::new(r * a.cos(), r * a.sin())
            })
            .collect()
    }

    #[test]
    fn filled_square_has_one_clockwise_outer_walk() {
        let mut pts = Vec::new();
        for i in 0..=20 {
            for j in 0..=20 {
                pts.push(DVec2::new(
                    i as f64 * 0.5,
                    j as f64 * 0.5 + 0.01 * ((i * j) % 3) as f64,
                ));
            }
        }
        let walks = rim_walks(&pts, 0.8).unwrap();
        assert_eq!(
            walks.len(),
            1,
            "{:?}",
            walks.iter().map(|w| w.area).collect::<Vec<_>>()
        );
        assert!((walks[0].area + 100.0).abs() < 1.0, "{}", walks[0].area);
        assert_eq!(walks[0].region, 0);
    }

    #[test]
    fn sampled_circle_gives_an_outer_walk_and_a_hollow() {
        // a ring of 2 rows: outer and inner rim walks
        let mut pts = ring(10.0, 200);
        pts.extend(ring(10.2, 200));
        let walks = rim_walks(&pts, 0.5).unwrap();
        let outer: Vec<_> = walks.iter().filter(|w| w.area < 0.0).collect();
        let inner: Vec<_> = walks.iter().filter(|w| w.area > 0.0).collect();
        assert_eq!(outer.len(), 1);
        assert_eq!(inner.len(), 1);
        assert!((outer[0].area.abs() - std::f64::consts::PI * 10.2f64.powi(2)).abs() < 2.0);
        assert!((inner[0].area - std::f64::consts::PI * 100.0).abs() < 2.0);
        assert_ne!(inner[0].region, 0);
    }

    #[test]
    fn collinear_and_tiny_inputs_give_none() {
        let line: Vec<DVec2> = (0..10)
            .map(|i| DVec2::new(i as f64, 2.0 * i as f64))
            .collect();
        assert!(rim_walks(&line, 1.0).is_none());
        assert!(rim_walks(&[DVec2::ZERO, DVec2::X], 1.0).is_none());
        assert!(rim_walks(&[], 1.0).is_none());
    }
}
