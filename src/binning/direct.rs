//! The direct mode's parallel binning: N parts of the file on N threads,
//! each into its own stretch of every slice's final vectors
//! ([`Binner::bin_parts`]), and when it pays ([`spread_over_parts`],
//! [`fits_direct`]).

use super::*;

impl Binner<'_> {
    /// Direct mode on all of `source`'s parts at once, one thread per part
    /// (instead of [`Binner::push`]): `part_counts[p][i]` is how many points
    /// part `p` of `part_counts.len()` ([`PointSource::read_part`]) gives
    /// slice `i`, from the histogram pass. Every slice's vectors are
    /// allocated at their final size and split into one disjoint stretch
    /// per part, so each thread writes its points where a sequential pass
    /// would have put them (file order within a slice: the output is the
    /// same). Slices are dispatched when every part is done; `on_chunk`
    /// sees each chunk's point count (progress). Returns the CPU seconds
    /// the part threads used.
    pub fn bin_parts(
        &mut self,
        source: &dyn PointSource,
        part_counts: &[SliceArray<u64>],
        chunk_points: usize,
        on_chunk: &(dyn Fn(usize) + Sync),
    ) -> Result<Result<f64, Stopped>> {
        let n = self.plan.counts.len();
        let skip = self.plan.skip_below as usize;
        let parts = part_counts.len();
        let consistent = self.is_direct()
            && self.open.is_empty()
            && parts > 0
            && part_counts.iter().all(|c| c.len() == n)
            && (skip..n)
                .all(|i| part_counts.iter().map(|c| c[i]).sum::<u64>() == self.plan.counts[i]);
        if !consistent {
            return Err(Error::internal(
                "the per-part counts do not match the slice counts",
                "pass 2's parallel binning; rerun with --threads 1 meanwhile",
            ));
        }
        // an entry with its final vectors for every slice that gets points
        for i in skip..n {
            let c = self.plan.counts[i] as usize;
            if c == 0 {
                continue;
            }
            self.open.push(Open {
                slice: i,
                direct: (Vec::with_capacity(c), Vec::with_capacity(c)),
                ..Open::default()
            });
            self.slot[i] = self.open.len() as u64;
            self.resident += c as u64 * POINT_BYTES;
        }
        self.stats.peak_resident = self.stats.peak_resident.max(self.resident);
        // one disjoint stretch of every entry's (uninitialised) capacity per
        // part; the vectors get their length only once every part has
        // written every slot of its stretch
        type Stretch<'s> = (&'s mut [MaybeUninit<DVec2>], &'s mut [MaybeUninit<f64>]);
        let entries = self.open.len();
        let mut views: Vec<Vec<Stretch<'_>>> =
            (0..parts).map(|_| Vec::with_capacity(entries)).collect();
        for e in self.open.iter_mut() {
            let c = self.plan.counts[e.slice] as usize;
            let (pts, hs) = &mut e.direct;
            let (mut pts, mut hs) = (
                &mut pts.spare_capacity_mut()[..c],
                &mut hs.spare_capacity_mut()[..c],
            );
            for (p, view) in views.iter_mut().enumerate() {
                let c = part_counts[p][e.slice] as usize;
                let (a, rest) = std::mem::take(&mut pts).split_at_mut(c);
                let (b, rest_h) = std::mem::take(&mut hs).split_at_mut(c);
                (pts, hs) = (rest, rest_h);
                view.push((a, b));
            }
        }
        let (normal, u, v) = (self.plan.normal, self.u, self.v);
        let tiling_ref: &Tiling = &self.plan.tiling;
        let (tiling, clamp, slot, cancel) = (
            tiling_ref.locator(),
            self.plan.clamp,
            &*self.slot,
            self.cancel,
        );
        let results: Vec<Result<f64>> = std::thread::scope(|s| {
            let handles: Vec<_> = views
                .into_iter()
                .enumerate()
                .map(|(p, mut view)| {
                    crate::error::spawn_scoped(s, "a binning thread", move || -> Result<f64> {
                        let cpu0 = crate::memory::thread_cpu_seconds();
                        for (pts, hs) in view.iter_mut() {
                            populate(pts);
                            populate(hs);
                        }
                        let mut at = vec![0usize; view.len()];
                        source.read_part(p, parts, chunk_points, &mut |c: &[DVec3]| {
                            if cancel.load(Ordering::Relaxed) {
                                return Err(crate::error::stopped());
                            }
                            for q in c {
                                let t = q.dot(normal);
                                let Some(i) = tiling.slab(t, clamp) else {
                                    continue;
                                };
                                if i < skip {
                                    continue;
                                }
                                let e = (slot[i] as usize).wrapping_sub(1);
                                let Some((pts, hs)) = view.get_mut(e) else {
                                    return Err(input_changed(i, Some(p), 0, 1));
                                };
                                let k = at[e];
                                if k >= pts.len() {
                                    return Err(input_changed(
                                        i,
                                        Some(p),
                                        pts.len() as u64,
                                        k as u64 + 1,
                                    ));
                                }
                                pts[k].write(DVec2::new(q.dot(u), q.dot(v)));
                                hs[k].write(t - tiling_ref.mid(i));
                                at[e] = k + 1;
                            }
                            on_chunk(c.len());
                            Ok(())
                        })?;
                        if let Some(e) = (0..view.len()).find(|&e| at[e] != view[e].0.len()) {
                            let i = (0..slot.len())
                                .find(|&i| slot[i] == e as u64 + 1)
                                .unwrap_or(0);
                            return Err(input_changed(
                                i,
                                Some(p),
                                view[e].0.len() as u64,
                                at[e] as u64,
                            ));
                        }
                        Ok(crate::memory::thread_cpu_seconds() - cpu0)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.and_then(|h| crate::error::join_pass_thread(h, "a binning thread")))
                .collect()
        });
        if self.cancel.load(Ordering::Relaxed) {
            return Ok(Err(Stopped));
        }
        let mut cpu = 0.0;
        for r in results {
            cpu += r?;
        }
        self.stats.parallel_parts = parts as u64;
        for e in self.open.iter_mut() {
            let c = self.plan.counts[e.slice] as usize;
            let (pts, hs) = &mut e.direct;
            // SAFETY: the parts' stretches tile `0..c` of both capacities
            // (checked above: the per-part counts sum to `c`), and every
            // part returned `Ok` only after writing each slot of its
            // stretch, in order (`at[e]` reached the stretch's length)
            unsafe {
                pts.set_len(c);
                hs.set_len(c);
            }
            e.received = c as u64;
            self.stats.points += c as u64;
            self.ready.insert(e.slice);
        }
        Ok(self.dispatch_ready(false)?.map(|()| cpu))
    }
}

/// Asks the kernel to back the whole pages of `v` with memory now, in one
/// call (`MADV_POPULATE_WRITE`), instead of one page fault per 4 KiB page as
/// the binner's writes first touch them. A hint: ignored where unsupported.
fn populate<T>(v: &mut [MaybeUninit<T>]) {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let start = v.as_mut_ptr() as usize;
        let end = start + std::mem::size_of_val(v);
        let from = start.next_multiple_of(PAGE);
        if end >= from + PAGE {
            // SAFETY: the range lies inside `v`; populating changes no
            // contents (the pages are the vector's own, still unwritten)
            unsafe {
                libc::madvise(
                    from as *mut libc::c_void,
                    (end - from) / PAGE * PAGE,
                    libc::MADV_POPULATE_WRITE,
                );
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

/// Whether binning the parts in parallel costs the workers little: at least
/// half of the points lie in slices that have points in more than one part
/// (`part_counts[p][i]`). Such a slice completes only in the last of its
/// parts even when the file is read in order, so handing it over once all
/// parts are done delays it little (shuffled or tile-ordered files: nearly
/// every slice). A file in slice order (scan lines along the axis, sorted)
/// has each slice within one part: it streams through the sequential binner,
/// which hands each slice over the moment its last point arrives.
pub fn spread_over_parts(part_counts: &[SliceArray<u64>]) -> bool {
    let n = part_counts.iter().map(|c| c.len()).max().unwrap_or(0);
    let (mut spread, mut total) = (0u64, 0u64);
    for i in 0..n {
        let counts = part_counts.iter().map(|c| c.get(i).copied().unwrap_or(0));
        let points: u64 = counts.clone().sum();
        total += points;
        if counts.filter(|&c| c > 0).count() > 1 {
            spread += points;
        }
    }
    total > 0 && 2 * spread >= total
}

/// Whether `points` still to bin fit the direct mode (see the module doc)
/// under `budget`.
pub fn fits_direct(points: u64, budget: u64) -> bool {
    points.saturating_mul(POINT_BYTES) <= budget / 2
}
