//! Whether a plan fits the memory budget: the least `--memory` it runs
//! under, and the refusal that names it (before pass 2, before anything in
//! OUTDIR changes).

use crate::binning::BinPlan;
use crate::memory::human_bytes;
use crate::{Error, Result};

/// Working memory a worker is charged per point of a slice it holds, on top
/// of the 24 bytes of the point itself (triangulation, graphs, copies).
/// Measured: with 240 the anonymous peak exceeded the budget by about
/// 200–400 B per point in flight on top of the fixed overhead (20M points /
/// 64 MiB: +19 MiB; 100M / 256 MiB: +83 MiB), so the geometry's working set is
/// about 450–650 B per point.
pub const WORKER_BYTES_PER_POINT: u64 = 640;

/// A slice with more than this many times the points of each neighbour
/// holds a face across the slicing axis: the memory hint does not suggest
/// thinner slices for it (they would not make it smaller).
pub const FACE_SLICE_RATIO: u64 = 4;

/// `x` (> 0) rounded down to `digits` significant digits, so that a
/// suggested thickness is never above the one computed.
fn round_down(x: f64, digits: i32) -> f64 {
    let e = x.abs().log10().floor() as i32 - (digits - 1);
    let p = 10f64.powi(e);
    let r = (x / p).floor() * p;
    if r > 0.0 && r.is_finite() {
        r
    } else {
        x
    }
}

/// The least `--memory` a plan runs under: the per-slice bookkeeping of
/// its `occupied` slices ([`crate::binning::reserved_bytes`], at most half of
/// the budget) plus room for its largest slice in flight (`largest`, bytes).
/// A refusal names this figure, so following its hint is accepted.
pub fn required_memory(occupied: u64, largest: u64) -> u64 {
    let reserve = crate::binning::reserved_bytes(occupied, 1);
    reserve
        .saturating_mul(2)
        .max(reserve.saturating_add(largest))
}

/// How a plan sits in the budget.
#[derive(Debug, Clone, Copy)]
pub(super) struct Fit {
    /// Bytes of the largest slice in flight.
    pub largest: u64,
    /// Slices that hold points.
    pub occupied: u64,
    /// Their bookkeeping, set aside from the budget ([`crate::binning::reserved_bytes`]).
    pub reserve: u64,
}

/// Per-slice bookkeeping is set aside from the budget first; a plan that
/// does not fit `memory` is refused here, with a `--memory` that fits it.
pub(super) fn check(plan: &BinPlan, memory: u64) -> Result<Fit> {
    let (big, cost) = plan.largest_slice();
    let occupied = plan.occupied();
    let reserve = crate::binning::reserved_bytes(occupied, 1);
    let needed = required_memory(occupied, cost);
    if memory >= needed {
        return Ok(Fit {
            largest: cost,
            occupied,
            reserve,
        });
    }
    let enough = needed.div_ceil(1 << 20);
    if cost <= memory.saturating_sub(reserve) {
        let total_slices = plan.counts.len();
        return Err(Error::usage(
            format!(
                "{occupied} of the {total_slices} slices hold points; their bookkeeping needs {} ({} B each), more than half of --memory {}",
                human_bytes(reserve),
                crate::binning::OPEN_SLICE_BYTES,
                human_bytes(memory)
            ),
            format!("use --memory {enough}MiB or more (enough for this plan), or fewer, thicker slices"),
        ));
    }
    let th = plan.tiling.range(big);
    let room = memory.saturating_sub(reserve).max(1);
    let counts = &plan.counts;
    let n = counts[big];
    // thinner slices help only when the slice's points spread
    // along the axis; a slice far fuller than both neighbours
    // holds a face across it (all its points at one height),
    // which stays whole in a slice however thin
    let neighbours = [big.checked_sub(1), Some(big + 1)]
        .into_iter()
        .flatten()
        .filter_map(|k| counts.get(k).copied())
        .max()
        .unwrap_or(0);
    let face = n > FACE_SLICE_RATIO * neighbours.max(1);
    let suggest = (th[1] - th[0]) * room as f64 / cost as f64 * 0.8;
    let thinner = if face {
        format!(
            " (thinner slices would not help: slice {big} holds {}× the points of its neighbours, a face across the axis)",
            n / neighbours.max(1)
        )
    } else if suggest.is_finite() && suggest > 0.0 {
        format!(
            ", or thinner slices (e.g. --thickness {})",
            crate::numfmt::approx(round_down(suggest, 2), 2)
        )
    } else {
        String::new()
    };
    Err(Error::usage(
        format!(
            "slice {big} holds {n} points and needs about {} while it is processed, more than --memory {} leaves after {} of per-slice bookkeeping for the {occupied} slices that hold points",
            human_bytes(cost),
            human_bytes(memory),
            human_bytes(reserve)
        ),
        format!("use --memory {enough}MiB or more (enough for this plan){thinner}"),
    ))
}
