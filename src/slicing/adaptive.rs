//! Adaptive thickness (`--adaptive`, paper §3): split a slice that tangles
//! several features, merge neighbours that carry the same information or
//! too few points.
//!
//! It runs as one extra pass after the histogram, before binning (the
//! tiling must be fixed for count-based completion). The pass counts points
//! per *half* slab and keeps a bounded uniform sample (reservoir) of each
//! half's projected points. The new slab edges are a subset of the half-slab
//! edges, so the new per-slice counts are exact sums of the half counts.
//!
//! Criteria (the constants below):
//! * **difference** `D(A, B)` of two point sets: rasterise both on a grid
//!   of cell `CELL_SPACINGS` (5) × the larger of the two samples' median nearest-neighbour
//!   distances; `D` is
//!   the fraction of occupied cells of either set with no occupied cell of
//!   the other within one cell (0: same outline, 1: disjoint outlines).
//! * **split**: a slab whose lower and upper halves differ by
//!   `D > SPLIT_DIFFERENCE` holds two different sections (a step, a hole
//!   that starts, a boss that ends): it becomes two slabs (one level).
//! * **merge**: neighbouring slabs are merged when one has fewer than
//!   `MIN_POINTS` points, or when they differ by `D < MERGE_DIFFERENCE`
//!   (same information), as long as the merged slab stays at most
//!   `MAX_MERGE` base thicknesses thick (the output keeps sampling the axis).

use glam::{DVec2, DVec3};

use crate::progress::Progress;
use crate::slicing::{SliceFrame, Tiling};
use crate::source::PointSource;
use crate::Result;

/// Halves that differ by more than this are split apart.
pub const SPLIT_DIFFERENCE: f64 = 0.2;
/// Neighbours that differ by less than this carry the same information.
pub const MERGE_DIFFERENCE: f64 = 0.05;
/// Grid cell of the difference measure, in median nearest-neighbour distances.
pub const CELL_SPACINGS: f64 = 5.0;
/// Slabs with fewer points are merged into a neighbour.
pub const MIN_POINTS: u64 = 30;
/// A merged slab is at most this many base slabs thick.
pub const MAX_MERGE: usize = 4;
/// Sample points kept per half slab (at most; less under a small budget).
pub const MAX_SAMPLE: usize = 2000;

/// A bounded uniform sample of a stream of points (reservoir sampling).
#[derive(Debug, Clone, Default)]
struct Reservoir {
    points: Vec<DVec2>,
    seen: u64,
}

impl Reservoir {
    fn offer(&mut self, p: DVec2, cap: usize, rng: &mut u64) {
        self.seen += 1;
        if self.points.len() < cap {
            self.points.push(p);
        } else {
            *rng ^= *rng << 13;
            *rng ^= *rng >> 7;
            *rng ^= *rng << 17;
            let j = (*rng % self.seen) as usize;
            if j < cap {
                self.points[j] = p;
            }
        }
    }
}

/// `D(a, b)`: see the module documentation. 0 when both are empty, 1 when
/// exactly one is.
pub fn difference(a: &[DVec2], b: &[DVec2]) -> f64 {
    if a.is_empty() && b.is_empty() {
        return 0.0;
    }
    if a.is_empty() || b.is_empty() {
        return 1.0;
    }
    // the cell follows the sparser set, so density differences alone do not count
    let nn_of = |s: &[DVec2]| {
        let v: Vec<DVec3> = s.iter().map(|p| p.extend(0.0)).collect();
        crate::source::spacing::median_nn(&v)
    };
    let nn = match (nn_of(a), nn_of(b)) {
        (Some(x), Some(y)) => x.max(y),
        (Some(x), None) | (None, Some(x)) => x,
        (None, None) => return 0.0,
    };
    let mut lo = DVec2::splat(f64::INFINITY);
    for p in a.iter().chain(b) {
        lo = lo.min(*p);
    }
    let cell = (CELL_SPACINGS * nn).max(1e-12);
    let key = |p: &DVec2| {
        let q = (*p - lo) / cell;
        (q.x as i64, q.y as i64)
    };
    use std::collections::HashSet;
    let ca: HashSet<(i64, i64)> = a.iter().map(key).collect();
    let cb: HashSet<(i64, i64)> = b.iter().map(key).collect();
    let near = |c: &(i64, i64), other: &HashSet<(i64, i64)>| {
        (-1..=1).any(|dx| (-1..=1).any(|dy| other.contains(&(c.0 + dx, c.1 + dy))))
    };
    let lonely =
        ca.iter().filter(|c| !near(c, &cb)).count() + cb.iter().filter(|c| !near(c, &ca)).count();
    lonely as f64 / (ca.len() + cb.len()) as f64
}

/// What the adaptive pass decided.
#[derive(Debug, Clone, PartialEq)]
pub struct Adapted {
    /// The new tiling.
    pub tiling: Tiling,
    /// Its per-slice counts.
    pub counts: Vec<u64>,
    /// Slabs split in two.
    pub splits: usize,
    /// Merges done (each removes one slab).
    pub merges: usize,
}

/// Decides the adaptive tiling from per-half counts and samples
/// (`halves[2i]`, `halves[2i+1]` are the lower and upper half of base slab `i`).
fn decide(base: &Tiling, half_counts: &[u64], halves: &[Vec<DVec2>]) -> Result<Adapted, String> {
    let n = base.len();
    // pieces: runs of half slabs [h0, h1)
    let mut pieces: Vec<(usize, usize)> = Vec::with_capacity(2 * n);
    let mut splits = 0;
    for i in 0..n {
        let (a, b) = (&halves[2 * i], &halves[2 * i + 1]);
        let both_full = half_counts[2 * i] >= MIN_POINTS && half_counts[2 * i + 1] >= MIN_POINTS;
        if both_full && difference(a, b) > SPLIT_DIFFERENCE {
            pieces.push((2 * i, 2 * i + 1));
            pieces.push((2 * i + 1, 2 * i + 2));
            splits += 1;
        } else {
            pieces.push((2 * i, 2 * i + 2));
        }
    }
    let count = |p: (usize, usize)| half_counts[p.0..p.1].iter().sum::<u64>();
    let sample =
        |p: (usize, usize)| -> Vec<DVec2> { halves[p.0..p.1].iter().flatten().copied().collect() };
    // merge sweep
    let mut merged: Vec<(usize, usize)> = Vec::with_capacity(pieces.len());
    let mut merges = 0;
    for p in pieces {
        if let Some(last) = merged.last_mut() {
            let fits = (p.1 - last.0) <= 2 * MAX_MERGE;
            let thin = count(*last) < MIN_POINTS || count(p) < MIN_POINTS;
            let same = fits && !thin && difference(&sample(*last), &sample(p)) < MERGE_DIFFERENCE;
            if fits && (thin || same) {
                last.1 = p.1;
                merges += 1;
                continue;
            }
        }
        merged.push(p);
    }
    // a thin last slab that could not merge forward merges backward
    if merged.len() >= 2 {
        let k = merged.len() - 1;
        if count(merged[k]) < MIN_POINTS && merged[k].1 - merged[k - 1].0 <= 2 * MAX_MERGE {
            merged[k - 1].1 = merged[k].1;
            merged.pop();
            merges += 1;
        }
    }
    let half_edge = |h: usize| {
        if h % 2 == 0 {
            base.edges()[h / 2]
        } else {
            base.mid(h / 2)
        }
    };
    let mut edges: Vec<f64> = merged.iter().map(|p| half_edge(p.0)).collect();
    edges.push(base.edges()[n]);
    let counts = merged.iter().map(|p| count(*p)).collect();
    Ok(Adapted {
        tiling: Tiling::from_edges(edges)?,
        counts,
        splits,
        merges,
    })
}

/// The half-slab tiling of `base`: every slab cut at its mid-height.
fn halves_of(base: &Tiling) -> Result<Tiling, String> {
    let mut e = Vec::with_capacity(2 * base.len() + 1);
    for i in 0..base.len() {
        e.push(base.edges()[i]);
        e.push(base.mid(i));
    }
    e.push(base.edges()[base.len()]);
    e.dedup();
    Tiling::from_edges(e)
}

/// Runs the adaptive pass over `src` and returns the new tiling, its
/// counts and a note for the user. `budget` bounds the samples' memory.
pub fn adapt(
    src: &dyn PointSource,
    tiling: &Tiling,
    counts: &[u64],
    normal: DVec3,
    clamp: bool,
    budget: u64,
    progress: &Progress,
) -> Result<(Tiling, Vec<u64>, String)> {
    let usage =
        |e: String| crate::Error::usage(e, "run without --adaptive, or with a thicker --thickness");
    let fine = halves_of(tiling).map_err(usage)?;
    if fine.len() != 2 * tiling.len() {
        return Ok((
            tiling.clone(),
            counts.to_vec(),
            "adaptive: slabs too thin to split".into(),
        ));
    }
    let cap = ((budget / 4) / (fine.len() as u64 * 16)).clamp(16, MAX_SAMPLE as u64) as usize;
    let frame = SliceFrame::new(normal, 0.0);
    let mut half_counts = vec![0u64; fine.len()];
    let mut res: Vec<Reservoir> = vec![Reservoir::default(); fine.len()];
    let mut rng = 0x2545_F491_4F6C_DD1Du64;
    let info = src.info();
    progress.begin_pass("adaptive", info.point_count, 0.0);
    let fine = fine.locator();
    src.read(crate::source::CHUNK_POINTS, &mut |c: &[DVec3]| {
        crate::signals::check()?;
        for p in c {
            let t = p.dot(normal);
            if let Some(j) = fine.slab(t, clamp) {
                half_counts[j] += 1;
                res[j].offer(DVec2::new(p.dot(frame.u), p.dot(frame.v)), cap, &mut rng);
            }
        }
        progress.advance(c.len() as u64);
        Ok(())
    })?;
    progress.end_pass();
    let total: u64 = counts.iter().sum();
    if half_counts.iter().sum::<u64>() != total {
        return Err(crate::Error::Resume {
            what: "the input changed while it was read (the adaptive pass counted a different number of points)".into(),
            hint: "make sure nothing writes the input during the run, then rerun with --force".into(),
        });
    }
    let halves: Vec<Vec<DVec2>> = res.into_iter().map(|r| r.points).collect();
    let a = decide(tiling, &half_counts, &halves).map_err(usage)?;
    let note = format!(
        "adaptive: {} slabs split, {} merges, {} → {} slices (split if halves differ by D > {SPLIT_DIFFERENCE}, merge if D < {MERGE_DIFFERENCE} or < {MIN_POINTS} points, at most {MAX_MERGE} slabs merged)",
        a.splits,
        a.merges,
        tiling.len(),
        a.tiling.len()
    );
    Ok((a.tiling, a.counts, note))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(r: f64, n: usize, phase: f64) -> Vec<DVec2> {
        (0..n)
            .map(|k| {
                let a = (k as f64 + phase) / n as f64 * std::f64::consts::TAU;
                DVec2::new(r * a.cos(), r * a.sin())
            })
            .collect()
    }

    #[test]
    fn difference_tells_same_from_different_sections() {
        let a = circle(20.0, 500, 0.0);
        let a2 = circle(20.0, 300, 0.5);
        let b = circle(10.0, 500, 0.0);
        assert!(
            difference(&a, &a2) < MERGE_DIFFERENCE,
            "{}",
            difference(&a, &a2)
        );
        assert!(difference(&a, &b) > 0.9);
        assert_eq!(difference(&[], &[]), 0.0);
        assert_eq!(difference(&a, &[]), 1.0);
    }

    #[test]
    fn a_step_inside_a_slab_is_split_and_alike_neighbours_merge() {
        // 6 base slabs of thickness 1; a radius step at z = 2.5 (inside slab 2);
        // slab 5 has only 10 points
        let base = Tiling::uniform(0.0, 6.0, 1.0).unwrap();
        let mut halves = Vec::new();
        let mut counts = Vec::new();
        for h in 0..12 {
            let z = h as f64 * 0.5;
            let pts = if h >= 10 {
                circle(10.0, 5, h as f64 * 0.1)
            } else if z < 2.5 {
                circle(20.0, 400, h as f64 * 0.1)
            } else {
                circle(10.0, 400, h as f64 * 0.1)
            };
            counts.push(pts.len() as u64);
            halves.push(pts);
        }
        let a = decide(&base, &counts, &halves).unwrap();
        assert_eq!(a.splits, 1);
        // slab 2 split at the step; [0,2.5) merged (same circle), [2.5,6]
        // merged (same circle, thin end; 3.5 ≤ MAX_MERGE base slabs)
        assert_eq!(a.tiling.edges(), &[0.0, 2.5, 6.0]);
        assert_eq!(a.counts, vec![2000, 2010]);
        assert_eq!(a.counts.iter().sum::<u64>(), counts.iter().sum::<u64>());
    }

    #[test]
    fn merges_are_capped() {
        let base = Tiling::uniform(0.0, 10.0, 1.0).unwrap();
        let halves: Vec<Vec<DVec2>> = (0..20).map(|h| circle(5.0, 300, h as f64 * 0.3)).collect();
        let counts = vec![300; 20];
        let a = decide(&base, &counts, &halves).unwrap();
        assert!(a.tiling.len() >= 3);
        for w in a.tiling.edges().windows(2) {
            assert!(w[1] - w[0] <= MAX_MERGE as f64 + 1e-9);
        }
    }
}
