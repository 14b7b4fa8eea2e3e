//! The block mode's buffers: each slice's points in fixed-size blocks,
//! pooled and reused, and spilled (largest first) when the budget would
//! break.

use super::*;

impl Binner<'_> {
    /// Bytes of the blocks (direct mode: the vectors) entry `o` holds.
    pub(super) fn held(&self, o: usize) -> u64 {
        let e = &self.open[o];
        if self.direct {
            return e.direct.0.capacity() as u64 * POINT_BYTES;
        }
        e.blocks.iter().map(|b| b.capacity() as u64).sum::<u64>() * POINT_BYTES
    }

    /// Gives entry `o` a new block: a full-size one (from the pool when
    /// possible) or, for the last few points, one of exactly `remaining`.
    /// Spills first if a new allocation would break the budget.
    pub(super) fn new_block(&mut self, o: usize, remaining: usize) -> Result<()> {
        let size = remaining.min(self.block).max(1);
        if size == self.block {
            if let Some(b) = self.pool.pop() {
                self.open[o].blocks.push(b);
                return Ok(());
            }
        }
        let need = size as u64 * POINT_BYTES;
        if self.resident + need + self.ledger.inflight() > self.plan.budget {
            self.enforce_budget(Some(o), need)?;
            if size == self.block {
                if let Some(b) = self.pool.pop() {
                    self.open[o].blocks.push(b);
                    return Ok(());
                }
            }
        }
        self.open[o].blocks.push(Vec::with_capacity(size));
        self.resident += need;
        self.stats.peak_resident = self.stats.peak_resident.max(self.resident);
        Ok(())
    }

    /// Returns blocks to the pool (full-size ones, while it has room) or frees them.
    pub(super) fn recycle(&mut self, blocks: Vec<Vec<DVec3>>) {
        for mut b in blocks {
            if b.capacity() == self.block && self.pool.len() < self.pool_max {
                b.clear();
                self.pool.push(b);
            } else {
                self.resident -= b.capacity() as u64 * POINT_BYTES;
            }
        }
    }

    /// When resident + in flight + `extra` exceeds the budget: frees pooled
    /// blocks, then spills buffers (largest first, never entry `keep`), until the
    /// buffers hold at most half of what the slices in flight and `extra`
    /// leave of the budget. (Half of the room, not half of the budget: with
    /// large slices in flight, and the workers' retained memory, a target
    /// below what is in flight would spill every buffer each time, and a
    /// file in slice order would spill nearly all its points.)
    pub(super) fn enforce_budget(&mut self, keep: Option<usize>, extra: u64) -> Result<()> {
        let inflight = self.ledger.inflight();
        if self.resident + inflight + extra <= self.plan.budget {
            return Ok(());
        }
        let goal = self.plan.budget.saturating_sub(inflight + extra) / 2;
        let mut order: Vec<usize> = (0..self.open.len())
            .filter(|&o| Some(o) != keep && !self.open[o].blocks.is_empty())
            .collect();
        order.sort_by_key(|&o| (std::cmp::Reverse(self.held(o)), self.open[o].slice));
        let mut order = order.into_iter();
        while self.resident > goal {
            if let Some(b) = self.pool.pop() {
                self.resident -= b.capacity() as u64 * POINT_BYTES;
                continue;
            }
            let Some(o) = order.next() else { break };
            let blocks = std::mem::take(&mut self.open[o].blocks);
            let i = self.open[o].slice;
            self.open[o].on_disk += self.spill.append(i, &blocks)?;
            self.recycle(blocks);
        }
        self.stats.spilled_bytes = self.spill.bytes_written;
        self.stats.spill_writes = self.spill.writes;
        Ok(())
    }
}

/// Points per block: about an eighth of the budget spread over the slices,
/// within 256..=8192 (4 KiB..128 KiB), so that one partial block per slice
/// never fills the budget.
pub(super) fn block_points(plan: &BinPlan) -> usize {
    let slices = plan.counts.len().max(1) as u64;
    (plan.budget / 8 / slices / POINT_BYTES).clamp(256, 8192) as usize
}
