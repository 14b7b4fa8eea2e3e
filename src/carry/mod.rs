//! Hole continuation across slices: a hole that an occluder hides in some
//! slices is carried over from the last slice that measured it.
//!
//! A slice alone cannot know about a hole whose walls have no point in its
//! slab. Its neighbours can. The writer passes every record, in slice
//! order, through one [`HoleCarry`], which follows each well-measured hole
//! from slice to slice (a *track*) and acts when the hole stops being
//! measured:
//!
//! * A track restores nothing until its hole has been measured well in two
//!   slices in a row with the same outline (one odd loop is not carried).
//! * A hole whose walls are measured over less than
//!   [`CarryParams::replace_below`] of the track's perimeter, and whose
//!   measured points lie on the track's outline, is replaced by the track's
//!   loop (the slice's own gap fill had too little to go on).
//! * A hole missing from a slice is carried into it only when the hole was
//!   disappearing into an occlusion — the slice before measured it in part,
//!   or it was already being carried — and the slice itself has no evidence
//!   against it: the hole's outline lies inside the slice's material (an odd
//!   number of the slice's loops contain it), no loop of the slice comes
//!   within the matching tolerance of it, and almost no point of the slab
//!   lies inside it ([`Occupancy`]; a scanned bottom face ends the track).
//!   A hole whose walls stay fully measured up to the slice where they stop
//!   has ended, and is not carried.
//!
//! A carried or replaced loop says so in its record (`carried`): the slice
//! it comes from and the fraction of it measured in this slice. Nothing else
//! of the record changes.
//!
//! The writer runs one continuation forward over the records it writes,
//! and, for each record, a fresh one backward over the [`LOOK_AHEAD`]
//! records after it (it holds them back that long), so a hole hidden in the
//! slices before the ones that measure it is restored too, up to
//! [`LOOK_AHEAD`] slices back. Loops one continuation carried are not
//! measurements for the other.
//!
//! This is pure code on records: no I/O, no threads. The forward state
//! between slices ([`HoleCarry::state`]) is small (one loop per open track)
//! and is saved in the journal, so a resumed run continues it exactly.

mod index;
mod occupancy;
mod plane;

pub use occupancy::{Occupancy, OCCUPANCY_CELLS};

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::geometry::grid::bounds;
use crate::geometry::hull::{contains, outline_distance, segment_distance, signed_area};
use crate::record::{CarriedFrom, LoopRecord, SliceRecord};
use crate::slicing::SliceFrame;
use crate::{Error, Result};
use index::{boxes_meet, BoxIndex, EdgeGrid};
use plane::PlaneLoop;

/// Tuning of the hole continuation. `Default` serves every scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CarryParams {
    /// Whether holes are carried at all (`xsect run --no-carry-holes`).
    pub enabled: bool,
    /// A hole whose gaps cover less than `1 - good_above` of its own
    /// outline starts a track; it renews its track when its measured walls
    /// also come within the matching tolerance of at least this fraction
    /// of the track's outline (by length: its *coverage* of the track).
    pub good_above: f64,
    /// A matched hole whose coverage is below this is replaced by the
    /// track's loop.
    pub replace_below: f64,
    /// So is one with more coverage (short of `good_above`) whose outline
    /// (gap fills and chords included) strays from the outline of a track
    /// measured all round farther than this many times the 90th percentile
    /// of its measured points' distances from it ...
    pub fill_stray: f64,
    /// ... and farther than this fraction of the track's equivalent radius.
    pub fill_floor: f64,
    /// A carried hole may hold at most this fraction of occupied cells
    /// (of those at least two cells, or half its radius, inside its outline).
    pub max_fill: f64,
    /// Matching tolerance: the larger of this many ε (1/3: twice the
    /// median 6th-neighbour distance under the default ε factor of 6; ε
    /// itself, the extraction's neighbourhood, is far wider than the
    /// walls' scatter) ...
    pub tol_eps: f64,
    /// ... and this fraction of the track's equivalent radius.
    pub tol_radius: f64,
    /// Fraction of a loop's measured feature points that must lie within
    /// the tolerance of a track's outline for the loop to be that track's.
    pub match_fraction: f64,
}

impl Default for CarryParams {
    fn default() -> Self {
        CarryParams {
            enabled: true,
            good_above: 0.9,
            replace_below: 0.5,
            fill_stray: 4.0,
            fill_floor: 0.05,
            max_fill: 0.1,
            tol_eps: 1.0 / 3.0,
            tol_radius: 0.1,
            match_fraction: 0.8,
        }
    }
}

/// Slices the writer holds back so that a continuation can run backwards
/// into the slice it writes: a hole hidden in the slices before the ones
/// that measure it is restored up to this many slices back.
pub const LOOK_AHEAD: usize = 16;

/// How a track left its last slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
enum TrackState {
    /// Measured well in the last slice.
    Measured,
    /// Measured in part, or carried: a missing hole is carried on.
    Fading,
}

/// One hole followed across slices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Track {
    /// The last well-measured loop, as written in `from_slice`.
    shape: LoopRecord,
    /// Slice the shape was measured in.
    from_slice: u64,
    /// That slice's mid-plane height (`dot(origin, normal)`).
    from_height: f64,
    state: TrackState,
    /// Measured well in two slices in a row with the same outline: only
    /// then does the track restore anything (one odd loop is not carried).
    confirmed: bool,
}

impl Track {
    /// The shape moved onto the plane at height `h` (along `normal`).
    fn moved(&self, normal: DVec3, h: f64) -> LoopRecord {
        let d = normal * (h - self.from_height);
        let mv = |p: &[f64; 3]| (DVec3::from_array(*p) + d).to_array();
        let mut l = self.shape.clone();
        l.feature_points = l.feature_points.iter().map(mv).collect();
        l.control_points = l.control_points.iter().map(mv).collect();
        l.points = 0;
        l
    }
}

/// The hole continuation over a run's records, in slice order.
#[derive(Debug, Clone)]
pub struct HoleCarry {
    params: CarryParams,
    tracks: Vec<Track>,
}

impl HoleCarry {
    /// A continuation with no tracks yet.
    pub fn new(params: CarryParams) -> Self {
        HoleCarry {
            params,
            tracks: Vec::new(),
        }
    }

    /// The state to save in the journal (JSON bytes).
    pub fn state(&self) -> Vec<u8> {
        serde_json::to_vec(&self.tracks).unwrap_or_default()
    }

    /// Continues from a saved [`state`](Self::state) (empty: a fresh start).
    pub fn restore(params: CarryParams, state: &[u8]) -> Result<Self> {
        if state.is_empty() {
            return Ok(HoleCarry::new(params));
        }
        let tracks: Vec<Track> = serde_json::from_slice(state).map_err(|e| {
            Error::usage(
                format!("the journal's hole-continuation state cannot be read: {e}"),
                "rerun with --force to start the job again",
            )
        })?;
        Ok(HoleCarry { params, tracks })
    }

    /// Whether the continuation is on.
    pub fn enabled(&self) -> bool {
        self.params.enabled
    }

    /// A continuation with the same parameters and no tracks.
    pub fn fresh(&self) -> Self {
        HoleCarry::new(self.params.clone())
    }

    /// Open tracks (holes being followed).
    pub fn tracks(&self) -> usize {
        self.tracks.len()
    }

    /// Passes one record (the next in slice order): replaces or adds the
    /// loops the tracks restore, and updates the tracks. `occupancy` is the
    /// slab's point occupancy in the record's plane coordinates; without it
    /// no hole is carried into a slice where it is missing. Loops already
    /// carried (by another continuation) are not measurements: they match
    /// no track, and a track does not carry a hole onto one.
    pub fn apply(&mut self, rec: &mut SliceRecord, occupancy: Option<&Occupancy>) {
        let (replaced, added) = self.step(rec, occupancy);
        for (i, l) in replaced {
            rec.loops[i] = l;
        }
        rec.loops.extend(added);
    }

    /// Updates the tracks with one record as [`apply`](Self::apply) does,
    /// without changing the record.
    pub fn observe(&mut self, rec: &SliceRecord, occupancy: Option<&Occupancy>) {
        let _ = self.step(rec, occupancy);
    }

    /// The loops to replace (index, loop) and to add, and the updated tracks.
    fn step(
        &mut self,
        rec: &SliceRecord,
        occupancy: Option<&Occupancy>,
    ) -> (Vec<(usize, LoopRecord)>, Vec<LoopRecord>) {
        if !self.params.enabled {
            return (Vec::new(), Vec::new());
        }
        if rec.error.is_some() {
            // nothing known about this slice: the tracks cannot continue across it
            self.tracks.clear();
            return (Vec::new(), Vec::new());
        }
        let p = &self.params;
        let frame = rec.plane.frame();
        let normal = frame.normal;
        let h = frame.origin.dot(normal);
        let eps = rec.epsilon.max(0.0);
        let loops: Vec<PlaneLoop> = rec.loops.iter().map(|l| PlaneLoop::of(l, &frame)).collect();
        let mut taken = vec![false; loops.len()];
        let index = BoxIndex::new(&loops);
        let mut keep = Vec::with_capacity(self.tracks.len());
        let mut added = Vec::new();
        let mut replaced = Vec::new();
        let tracks = std::mem::take(&mut self.tracks);
        for mut t in tracks {
            // the plane coordinates do not depend on the height: the shape
            // is only moved onto this plane when it is written into it
            let tloop = PlaneLoop::of(&t.shape, &frame);
            let tpoly = &tloop.poly;
            if tpoly.len() < 3 {
                continue;
            }
            let area = signed_area(tpoly).abs();
            let radius = (area / std::f64::consts::PI).sqrt();
            let tol = (p.tol_eps * eps).max(p.tol_radius * radius);
            let (tlo, thi) = bounds(tpoly);
            // the slice's hole that is this track's, if any
            let mut best: Option<(usize, f64)> = None;
            let pad = DVec2::splat(tol);
            let nearby = index.near(tlo - pad, thi + pad, loops.len());
            for &i in &nearby {
                let l = &loops[i];
                if taken[i]
                    || !rec.loops[i].hole
                    || !rec.loops[i].closed
                    || rec.loops[i].carried.is_some()
                {
                    continue;
                }
                if !boxes_meet(l.lo, l.hi, tlo, thi, tol) {
                    continue;
                }
                let f = l.near_fraction(tpoly, tol);
                if f >= p.match_fraction && best.is_none_or(|(_, bf)| f > bf) {
                    best = Some((i, f));
                }
            }
            if let Some((i, _)) = best {
                taken[i] = true;
                let l = &loops[i];
                let m = tloop.covered_by(l, tol);
                if m >= p.good_above && l.measured_fraction() >= p.good_above {
                    t.shape.clone_from(&rec.loops[i]);
                    t.shape.carried = None;
                    t.from_slice = rec.slice;
                    t.from_height = h;
                    t.state = TrackState::Measured;
                    t.confirmed = true;
                } else if !t.confirmed {
                    continue; // seen well once only: not enough to go on
                } else {
                    // too little of it measured; or, against a track measured
                    // all round, an outline that leaves the track's farther
                    // than the measured walls stray, several times over (a
                    // fill or a chord across a bore the slices before saw round)
                    let stray = t.shape.gaps.is_empty() && {
                        let limit =
                            (p.fill_stray * l.measured_deviation(tpoly)).max(p.fill_floor * radius);
                        l.stray_distance(tpoly) > limit
                    };
                    if m < p.replace_below || stray {
                        let mut r = t.moved(normal, h);
                        r.points = rec.loops[i].points;
                        r.carried = Some(CarriedFrom {
                            slice: t.from_slice,
                            measured: m.min(1.0),
                        });
                        replaced.push((i, r));
                    }
                    t.state = TrackState::Fading;
                }
                keep.push(t);
                continue;
            }
            if t.state != TrackState::Fading || !t.confirmed {
                continue; // fully measured up to here: the hole ended
            }
            // missing: carry it only where nothing in this slice contradicts it
            let Some(centre) = centroid(tpoly) else {
                continue;
            };
            let depth = index
                .near(centre, centre, loops.len())
                .into_iter()
                .filter(|&i| {
                    let l = &loops[i];
                    rec.loops[i].closed && l.poly.len() >= 3 && contains(&l.poly, centre)
                })
                .count();
            if depth % 2 == 0 {
                continue; // not inside material
            }
            let tgrid = EdgeGrid::new(tpoly, |_| true, tol);
            let clear = nearby.iter().map(|&i| &loops[i]).all(|l| {
                !boxes_meet(l.lo, l.hi, tlo, thi, tol)
                    || l.poly.iter().all(|q| {
                        !boxes_meet(*q, *q, tlo, thi, tol)
                            || (!tgrid.near(*q, tol) && !contains(tpoly, *q))
                    })
            });
            if !clear {
                continue;
            }
            // the hole's own walls lie on its outline: look two cells inside it
            let empty = occupancy
                .and_then(|o| o.fill_inside(tpoly, (2.0 * o.cell()).min(0.5 * radius)))
                .is_some_and(|f| f <= p.max_fill);
            if !empty {
                continue;
            }
            let mut r = t.moved(normal, h);
            r.carried = Some(CarriedFrom {
                slice: t.from_slice,
                measured: 0.0,
            });
            added.push(r);
            keep.push(t);
        }
        // well-measured holes no track took start tracks of their own
        for (i, l) in loops.iter().enumerate() {
            let r = &rec.loops[i];
            if taken[i] || !r.hole || !r.closed || r.carried.is_some() || l.poly.len() < 3 {
                continue;
            }
            if l.measured_fraction() >= p.good_above {
                keep.push(Track {
                    shape: r.clone(),
                    from_slice: rec.slice,
                    from_height: h,
                    state: TrackState::Measured,
                    confirmed: false,
                });
            }
        }
        self.tracks = keep;
        (replaced, added)
    }
}

fn centroid(poly: &[DVec2]) -> Option<DVec2> {
    let n = poly.len();
    let (mut a, mut c) = (0.0, DVec2::ZERO);
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let w = p.perp_dot(q);
        a += w;
        c += (p + q) * w;
    }
    (a.abs() > 0.0).then(|| c / (3.0 * a))
}

#[cfg(test)]
mod tests;
