//! The conversion loops of the fixed-layout binary readers (uncompressed LAS,
//! binary little-endian PLY): one pass over the mapped records that writes
//! the f64 points into the chunk buffer and, in the same loop, tracks the
//! chunk's bounds and whether any coordinate is NaN.
//!
//! The loops are written for the auto-vectoriser: fixed-size arrays from
//! `chunks_exact`, `from_le_bytes` on whole arrays, per-lane min/max
//! accumulators and no branch per point. A chunk whose probe is not
//! [`Probe::clean`] (a NaN seen, or an infinite bound) goes through the exact
//! filter of [`super::emit::ChunkStats::take`], so non-finite points are
//! dropped and counted just as before.

use glam::DVec3;

use crate::hint::prefetch;

// The packed kernels store f64 lanes straight into `[DVec3]`: glam's `DVec3`
// is `repr(C)` { x, y, z } with no padding.
const _: () = assert!(core::mem::size_of::<DVec3>() == 24 && core::mem::align_of::<DVec3>() == 8);

/// How far ahead of the record being converted the input is prefetched.
/// Measured on the 50M-point benchmark files (reader plus a summing sink,
/// best of 3): without the prefetch float32 PLY is 10 % slower, float64 PLY
/// 24 %, LAS PF1 17 %; 1–4 KiB ahead are all within noise of each other.
const PREFETCH_AHEAD: usize = 2048;

/// What one conversion pass saw of its chunk.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Probe {
    /// Smallest x, y, z written (NaNs are ignored by the comparisons).
    pub(crate) lo: DVec3,
    /// Largest x, y, z written.
    pub(crate) hi: DVec3,
    /// False when the sum of the coordinates is not finite: a NaN or an
    /// infinity was written (or, harmlessly, finite values overflowed).
    pub(crate) finite_sum: bool,
}

impl Probe {
    /// True when every point written is certainly finite (a finite sum of
    /// all coordinates; NaN and infinities propagate through additions), and
    /// the chunk was not empty (empty bounds are infinite). Anything else goes
    /// down the exact path.
    #[inline]
    pub(crate) fn clean(&self) -> bool {
        self.finite_sum && self.lo.is_finite() && self.hi.is_finite()
    }

    /// Folds lane accumulators (lane `k` holds axis `k % 3`) into a probe.
    #[inline(always)]
    fn from_lanes<const L: usize>(lo: &[f64; L], hi: &[f64; L], sum: &[f64; L]) -> Probe {
        let (mut l, mut h) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for k in 0..L {
            l[k % 3] = l[k % 3].min(lo[k]);
            h[k % 3] = h[k % 3].max(hi[k]);
        }
        Probe {
            lo: DVec3::from_array(l),
            hi: DVec3::from_array(h),
            finite_sum: sum.iter().sum::<f64>().is_finite(),
        }
    }

    /// The probe of two parts of one chunk.
    #[inline]
    fn merge(&self, o: &Probe) -> Probe {
        Probe {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
            finite_sum: self.finite_sum && o.finite_sum,
        }
    }
}

/// The `N` bytes at `at` (zeros when out of range, which the callers'
/// offsets inside fixed-size records never are; the check folds away).
#[inline(always)]
fn bytes_at<const N: usize>(b: &[u8], at: usize) -> [u8; N] {
    b.get(at..)
        .and_then(|s| s.first_chunk::<N>())
        .copied()
        .unwrap_or([0; N])
}

/// `if v < m { v } else { m }`: keeps `m` when `v` is NaN; compiles to `minps`/`minpd`.
#[inline(always)]
fn lower<T: PartialOrd + Copy>(v: T, m: T) -> T {
    if v < m {
        v
    } else {
        m
    }
}

/// `if v > m { v } else { m }`: keeps `m` when `v` is NaN; compiles to `maxps`/`maxpd`.
#[inline(always)]
fn higher<T: PartialOrd + Copy>(v: T, m: T) -> T {
    if v > m {
        v
    } else {
        m
    }
}

/// Converts the `stride`-byte records of `block` whose x, y, z are adjacent
/// little-endian float32 at byte `off` (`off + 12 <= stride`) into `out`
/// (one point per record; `out` is as long as the block has records).
pub(crate) fn f32_xyz(block: &[u8], stride: usize, off: usize, out: &mut [DVec3]) -> Probe {
    if stride == 12 && off == 0 {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU was just found to support AVX.
                return unsafe { f32_packed_avx(block, out) };
            }
            // SAFETY: SSE2 is part of the x86_64 baseline: every x86_64 CPU has it.
            return unsafe { f32_packed_sse2(block, out) };
        }
        #[cfg(not(target_arch = "x86_64"))]
        return f32_packed(block, out);
    }
    f32_strided(block, stride, off, out)
}

/// [`f32_packed_sse2`] for CPUs with AVX: the three-operand VEX forms save
/// the register copies SSE's destructive min/max need, and one 256-bit
/// `vcvtps2pd` converts four floats into four doubles stored 32 bytes at a
/// time (13 instead of 25 instructions per four points; measured ~10 %
/// faster on the 50M-point float32 PLY benchmark, see BENCHMARKS.md).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn f32_packed_avx(block: &[u8], out: &mut [DVec3]) -> Probe {
    // SAFETY: AVX (and so SSE2) is enabled here, which `AVX = true` needs.
    unsafe { f32_packed_body::<true>(block, out) }
}

/// [`f32_xyz`] one record at a time.
fn f32_strided(block: &[u8], stride: usize, off: usize, out: &mut [DVec3]) -> Probe {
    strided::<f32>(block, stride, off, out)
}

/// [`f32_xyz`] for 12-byte records (x, y, z and nothing else): the block is
/// one float32 stream, converted four points (48 bytes, three SSE registers
/// whose lanes hold the axes in a fixed period-3 pattern) at a time. Written
/// with SSE2 intrinsics (part of the x86_64 baseline): the auto-vectoriser
/// splits this loop into 2-lane pieces and spills its accumulators.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
fn f32_packed_sse2(block: &[u8], out: &mut [DVec3]) -> Probe {
    // SAFETY: SSE2 is enabled here, which `AVX = false` needs.
    unsafe { f32_packed_body::<false>(block, out) }
}

/// The loop of [`f32_packed_sse2`] (`AVX = false`: two 128-bit conversions
/// and stores per register) and [`f32_packed_avx`] (`AVX = true`: one
/// 256-bit conversion and store), inlined into each so that it is compiled
/// with that function's target features.
///
/// # Safety
/// The CPU must support SSE2, and AVX when `AVX` is true.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn f32_packed_body<const AVX: bool>(block: &[u8], out: &mut [DVec3]) -> Probe {
    use core::arch::x86_64::{
        __m128, _mm256_cvtps_pd, _mm256_storeu_pd, _mm_add_ps, _mm_cvtps_pd, _mm_loadu_ps,
        _mm_max_ps, _mm_min_ps, _mm_movehl_ps, _mm_set1_ps, _mm_setzero_ps, _mm_storeu_pd,
        _mm_storeu_ps,
    };
    let lanes = |v: __m128| -> [f64; 4] {
        let mut f = [0f32; 4];
        // SAFETY: `f` is 16 writable bytes; `_mm_storeu_ps` has no alignment
        // requirement; SSE2 is there (the caller's contract).
        unsafe { _mm_storeu_ps(f.as_mut_ptr(), v) };
        f.map(f64::from)
    };
    let mut lo = [_mm_set1_ps(f32::INFINITY); 3];
    let mut hi = [_mm_set1_ps(f32::NEG_INFINITY); 3];
    let mut sum = [_mm_setzero_ps(); 3];
    let groups = block.chunks_exact(48);
    let rest = groups.remainder();
    let mut outs = out.chunks_exact_mut(4);
    for (g, o) in groups.zip(outs.by_ref()) {
        prefetch(g.as_ptr().wrapping_add(PREFETCH_AHEAD));
        let Ok(g) = <&[u8; 48]>::try_from(g) else {
            continue;
        };
        let Ok(o) = <&mut [DVec3; 4]>::try_from(o) else {
            continue;
        };
        // The 48 input bytes are 12 float32 in output order (x0 y0 z0 x1 |
        // y1 z1 x2 y2 | z2 x3 y3 z3), and `[DVec3; 4]` is 12 f64 in the same
        // order (`DVec3` is `repr(C)` { x, y, z }): each half register
        // converts to two output doubles, stored 16 bytes at a time.
        let src = g.as_ptr().cast::<f32>();
        let dst = o.as_mut_ptr().cast::<f64>();
        for i in 0..3 {
            // SAFETY: `g` holds 48 readable bytes, so `src + 4i .. + 4` is in
            // bounds (16 bytes at offset 16i); `o` holds 96 writable bytes
            // (four `repr(C)` DVec3 of three f64), so `dst + 4i .. + 4` is in
            // bounds; unaligned loads and stores have no alignment
            // requirement; SSE2, and AVX on the AVX path, are there (the
            // caller's contract).
            unsafe {
                let v = _mm_loadu_ps(src.add(4 * i));
                // `min(v, lo)` returns `lo` when `v` is NaN; the sum catches it.
                lo[i] = _mm_min_ps(v, lo[i]);
                hi[i] = _mm_max_ps(v, hi[i]);
                sum[i] = _mm_add_ps(sum[i], v);
                if AVX {
                    _mm256_storeu_pd(dst.add(4 * i), _mm256_cvtps_pd(v));
                } else {
                    _mm_storeu_pd(dst.add(4 * i), _mm_cvtps_pd(v));
                    _mm_storeu_pd(dst.add(4 * i + 2), _mm_cvtps_pd(_mm_movehl_ps(v, v)));
                }
            }
        }
    }
    let flat = |a: [__m128; 3]| {
        let mut r = [0f64; 12];
        for (i, v) in a.into_iter().enumerate() {
            r[4 * i..4 * i + 4].copy_from_slice(&lanes(v));
        }
        r
    };
    let tail = f32_strided(rest, 12, 0, outs.into_remainder());
    Probe::from_lanes(&flat(lo), &flat(hi), &flat(sum)).merge(&tail)
}

/// [`f32_xyz`] for 12-byte records (x, y, z and nothing else): the block is
/// one float32 stream, converted four points (48 bytes) at a time.
/// The portable [`f32_packed_sse2`] (tested against it on x86_64).
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
fn f32_packed(block: &[u8], out: &mut [DVec3]) -> Probe {
    packed::<f32, 12>(block, out)
}

/// Converts the `stride`-byte records of `block` whose x, y, z are adjacent
/// little-endian float64 at byte `off` (`off + 24 <= stride`) into `out`.
pub(crate) fn f64_xyz(block: &[u8], stride: usize, off: usize, out: &mut [DVec3]) -> Probe {
    if stride == 24 && off == 0 {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: SSE2 is part of the x86_64 baseline: every x86_64 CPU has it.
        return unsafe { f64_packed_sse2(block, out) };
        #[cfg(not(target_arch = "x86_64"))]
        return f64_packed(block, out);
    }
    f64_strided(block, stride, off, out)
}

/// [`f64_xyz`] one record at a time.
fn f64_strided(block: &[u8], stride: usize, off: usize, out: &mut [DVec3]) -> Probe {
    strided::<f64>(block, stride, off, out)
}

/// [`f64_xyz`] for 24-byte records: two points (48 bytes, three SSE
/// registers with the axes in a period-3 lane pattern) at a time, with SSE2
/// intrinsics like [`f32_packed_sse2`] (the auto-vectorised loop keeps its
/// sums on the stack).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
fn f64_packed_sse2(block: &[u8], out: &mut [DVec3]) -> Probe {
    use core::arch::x86_64::{
        __m128d, _mm_add_pd, _mm_cvtsd_f64, _mm_max_pd, _mm_min_pd, _mm_set1_pd, _mm_set_pd,
        _mm_setzero_pd, _mm_unpackhi_pd,
    };
    #[inline]
    #[target_feature(enable = "sse2")]
    fn lanes(v: __m128d) -> [f64; 2] {
        [_mm_cvtsd_f64(v), _mm_cvtsd_f64(_mm_unpackhi_pd(v, v))]
    }
    let mut lo = [_mm_set1_pd(f64::INFINITY); 3];
    let mut hi = [_mm_set1_pd(f64::NEG_INFINITY); 3];
    let mut sum = [_mm_setzero_pd(); 3];
    let groups = block.chunks_exact(48);
    let rest = groups.remainder();
    let mut outs = out.chunks_exact_mut(2);
    for (g, o) in groups.zip(outs.by_ref()) {
        prefetch(g.as_ptr().wrapping_add(PREFETCH_AHEAD));
        let Ok(g) = <&[u8; 48]>::try_from(g) else {
            continue;
        };
        let mut f = [0f64; 6];
        for i in 0..3 {
            let v = _mm_set_pd(
                f64::from_le_bytes(bytes_at(g, 16 * i + 8)),
                f64::from_le_bytes(bytes_at(g, 16 * i)),
            );
            // `min(v, lo)` returns `lo` when `v` is NaN; the sum catches it.
            lo[i] = _mm_min_pd(v, lo[i]);
            hi[i] = _mm_max_pd(v, hi[i]);
            sum[i] = _mm_add_pd(sum[i], v);
            let [a, b] = lanes(v);
            f[2 * i] = a;
            f[2 * i + 1] = b;
        }
        o.copy_from_slice(&[DVec3::new(f[0], f[1], f[2]), DVec3::new(f[3], f[4], f[5])]);
    }
    let flat = |a: [__m128d; 3]| {
        let mut r = [0f64; 6];
        for (i, v) in a.into_iter().enumerate() {
            r[2 * i..2 * i + 2].copy_from_slice(&lanes(v));
        }
        r
    };
    let tail = f64_strided(rest, 24, 0, outs.into_remainder());
    Probe::from_lanes(&flat(lo), &flat(hi), &flat(sum)).merge(&tail)
}

/// The portable [`f64_packed_sse2`] (tested against it on x86_64).
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
fn f64_packed(block: &[u8], out: &mut [DVec3]) -> Probe {
    packed::<f64, 6>(block, out)
}

/// A little-endian float type of the binary formats: the scalar of the
/// portable kernels ([`strided`], [`packed`]).
trait Lane: Copy + PartialOrd + core::ops::AddAssign {
    /// Bytes per value.
    const BYTES: usize;
    /// +∞, −∞ and 0 (the start of the min, max and sum accumulators).
    const INF: Self;
    const NEG_INF: Self;
    const ZERO: Self;
    /// The value at byte `at` of `b` (0 when out of range, see [`bytes_at`]).
    fn read(b: &[u8], at: usize) -> Self;
    /// The value as f64 (exact).
    fn widen(self) -> f64;
}

/// [`Lane`] for the float types, which differ only in their name.
macro_rules! impl_lane {
    ($($t:ty),*) => {$(
        impl Lane for $t {
            const BYTES: usize = core::mem::size_of::<$t>();
            const INF: Self = <$t>::INFINITY;
            const NEG_INF: Self = <$t>::NEG_INFINITY;
            const ZERO: Self = 0.0;
            #[inline(always)]
            fn read(b: &[u8], at: usize) -> Self {
                <$t>::from_le_bytes(bytes_at(b, at))
            }
            #[inline(always)]
            fn widen(self) -> f64 {
                f64::from(self)
            }
        }
    )*};
}
impl_lane!(f32, f64);

/// The records of `block` (`stride` bytes, x, y, z adjacent at byte `off`)
/// one at a time, with per-axis bounds and sums.
fn strided<T: Lane>(block: &[u8], stride: usize, off: usize, out: &mut [DVec3]) -> Probe {
    let mut lo = [T::INF; 3];
    let mut hi = [T::NEG_INF; 3];
    let mut sum = [T::ZERO; 3];
    for (r, o) in block.chunks_exact(stride.max(1)).zip(out.iter_mut()) {
        prefetch(r.as_ptr().wrapping_add(PREFETCH_AHEAD));
        let mut f = [0f64; 3];
        for k in 0..3 {
            let v = T::read(r, off + k * T::BYTES);
            sum[k] += v;
            lo[k] = lower(v, lo[k]);
            hi[k] = higher(v, hi[k]);
            f[k] = v.widen();
        }
        *o = DVec3::from_array(f);
    }
    Probe::from_lanes(&lo.map(T::widen), &hi.map(T::widen), &sum.map(T::widen))
}

/// Packed x, y, z records (nothing else), 48 bytes — `L` values, `L / 3`
/// points — at a time, with per-lane bounds and sums: the portable
/// counterpart of the SSE2/AVX kernels (tested against them on x86_64).
fn packed<T: Lane, const L: usize>(block: &[u8], out: &mut [DVec3]) -> Probe {
    let mut lo = [T::INF; L];
    let mut hi = [T::NEG_INF; L];
    let mut sum = [T::ZERO; L];
    let groups = block.chunks_exact(48);
    let rest = groups.remainder();
    let mut outs = out.chunks_exact_mut(L / 3);
    for (g, o) in groups.zip(outs.by_ref()) {
        prefetch(g.as_ptr().wrapping_add(PREFETCH_AHEAD));
        let mut f = [0f64; L];
        for k in 0..L {
            let v = T::read(g, T::BYTES * k);
            sum[k] += v;
            lo[k] = lower(v, lo[k]);
            hi[k] = higher(v, hi[k]);
            f[k] = v.widen();
        }
        for (p, q) in o.iter_mut().enumerate() {
            *q = DVec3::new(f[3 * p], f[3 * p + 1], f[3 * p + 2]);
        }
    }
    let tail = strided::<T>(rest, 3 * T::BYTES, 0, outs.into_remainder());
    Probe::from_lanes(&lo.map(T::widen), &hi.map(T::widen), &sum.map(T::widen)).merge(&tail)
}

/// Converts the `stride`-byte LAS point records of `block` into world
/// coordinates `X * scale + offset` in `out` (x, y, z are the record's first
/// 12 bytes, little-endian i32). The coordinates are finite by the header
/// checks, so the probe only tracks bounds.
pub(crate) fn las_xyz(
    block: &[u8],
    stride: usize,
    scale: [f64; 3],
    offset: [f64; 3],
    out: &mut [DVec3],
) -> Probe {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (r, o) in block.chunks_exact(stride.max(1)).zip(out.iter_mut()) {
        prefetch(r.as_ptr().wrapping_add(PREFETCH_AHEAD));
        let a = r.first_chunk::<12>().copied().unwrap_or([0; 12]);
        let mut f = [0f64; 3];
        for k in 0..3 {
            let v = f64::from(i32::from_le_bytes(bytes_at(&a, 4 * k))) * scale[k] + offset[k];
            lo[k] = lower(v, lo[k]);
            hi[k] = higher(v, hi[k]);
            f[k] = v;
        }
        *o = DVec3::from_array(f);
    }
    Probe::from_lanes(&lo, &hi, &[0.0; 3])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::emit::{ChunkStats, SplitMix};

    /// Finite points of `pts` and their bounds, the slow obvious way.
    fn reference(pts: &[[f64; 3]]) -> (Vec<DVec3>, Option<(DVec3, DVec3)>) {
        let keep: Vec<DVec3> = pts
            .iter()
            .map(|p| DVec3::from_array(*p))
            .filter(|p| p.is_finite())
            .collect();
        let b = keep.first().map(|f| {
            keep.iter()
                .fold((*f, *f), |(l, h), p| (l.min(*p), h.max(*p)))
        });
        (keep, b)
    }

    fn values(rng: &mut SplitMix, n: usize, specials: bool) -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| {
                let mut p = [0.0; 3];
                for v in &mut p {
                    *v = (rng.below(2_000_001) as f64 - 1e6) / 64.0;
                    if specials {
                        *v = match rng.below(40) {
                            0 => f64::NAN,
                            1 => f64::INFINITY,
                            2 => f64::NEG_INFINITY,
                            _ => *v,
                        };
                    }
                }
                p
            })
            .collect()
    }

    /// Runs a kernel over `n`-point records and checks points, skips and bounds.
    fn check(
        n: usize,
        pts: &[[f64; 3]],
        run: &dyn Fn(&mut [DVec3]) -> Probe,
        want: &dyn Fn(&[f64; 3]) -> [f64; 3],
    ) {
        let conv: Vec<[f64; 3]> = pts.iter().map(want).collect();
        let (keep, bounds) = reference(&conv);
        let mut out = vec![DVec3::ZERO; n];
        let probe = run(&mut out);
        let mut st = ChunkStats::default();
        let kept = st.take_probed(&mut out, &probe);
        assert_eq!(&out[..kept], &keep[..], "n = {n}");
        let s = st.finish(0);
        assert_eq!(s.points as usize, keep.len());
        assert_eq!(s.skipped_nonfinite as usize, n - keep.len());
        match (s.bounds, bounds) {
            (Some(b), Some((l, h))) => {
                assert_eq!(b.min, l.to_array());
                assert_eq!(b.max, h.to_array());
            }
            (None, None) => {}
            (a, b) => panic!("bounds {a:?} vs {b:?}"),
        }
    }

    #[test]
    fn kernels_match_the_obvious_conversion() {
        let mut rng = SplitMix(7);
        for n in [0usize, 1, 2, 3, 4, 5, 7, 8, 9, 63, 64, 65, 1000] {
            for specials in [false, true] {
                let pts = values(&mut rng, n, specials);
                // float32, packed (stride 12) and inside a 20-byte record at byte 4
                for (stride, off) in [(12usize, 0usize), (20, 4)] {
                    let mut bytes = vec![0xa5u8; n * stride];
                    for (i, p) in pts.iter().enumerate() {
                        for (k, v) in p.iter().enumerate() {
                            let at = i * stride + off + 4 * k;
                            bytes[at..at + 4].copy_from_slice(&(*v as f32).to_le_bytes());
                        }
                    }
                    let want = |p: &[f64; 3]| p.map(|v| f64::from(v as f32));
                    check(n, &pts, &|out| f32_xyz(&bytes, stride, off, out), &want);
                    if stride == 12 {
                        check(n, &pts, &|out| f32_packed(&bytes, out), &want);
                        // `f32_xyz` takes the AVX kernel where the CPU has it;
                        // the SSE2 one must agree as well.
                        #[cfg(target_arch = "x86_64")]
                        // SAFETY: SSE2 is part of the x86_64 baseline.
                        check(
                            n,
                            &pts,
                            &|out| unsafe { f32_packed_sse2(&bytes, out) },
                            &want,
                        );
                    }
                }
                // float64, packed (stride 24) and inside a 32-byte record at byte 8
                for (stride, off) in [(24usize, 0usize), (32, 8)] {
                    let mut bytes = vec![0x5au8; n * stride];
                    for (i, p) in pts.iter().enumerate() {
                        for (k, v) in p.iter().enumerate() {
                            let at = i * stride + off + 8 * k;
                            bytes[at..at + 8].copy_from_slice(&v.to_le_bytes());
                        }
                    }
                    check(n, &pts, &|out| f64_xyz(&bytes, stride, off, out), &|p| *p);
                    if stride == 24 {
                        check(n, &pts, &|out| f64_packed(&bytes, out), &|p| *p);
                    }
                }
                // LAS: i32 records of 28 bytes
                if !specials {
                    let (s, o) = ([0.01, 0.02, -0.001], [100.0, -5.0, 0.5]);
                    let mut bytes = vec![0x33u8; n * 28];
                    for (i, p) in pts.iter().enumerate() {
                        for (k, v) in p.iter().enumerate() {
                            let at = i * 28 + 4 * k;
                            bytes[at..at + 4].copy_from_slice(&(*v as i32).to_le_bytes());
                        }
                    }
                    check(n, &pts, &|out| las_xyz(&bytes, 28, s, o, out), &|p| {
                        [0, 1, 2].map(|k| f64::from(p[k] as i32) * s[k] + o[k])
                    });
                }
            }
        }
    }

    #[test]
    fn a_huge_finite_sum_takes_the_exact_path_and_keeps_every_point() {
        let n = 64;
        let mut bytes = Vec::new();
        for _ in 0..n {
            for _ in 0..3 {
                bytes.extend_from_slice(&(f32::MAX).to_le_bytes());
            }
        }
        let mut out = vec![DVec3::ZERO; n];
        let probe = f32_xyz(&bytes, 12, 0, &mut out);
        assert!(!probe.clean(), "the f32 lane sums overflow");
        let mut st = ChunkStats::default();
        assert_eq!(st.take_probed(&mut out, &probe), n);
        assert_eq!(st.finish(0).skipped_nonfinite, 0);
    }
}
