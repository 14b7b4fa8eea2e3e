//! A tiny deterministic random number generator: xoshiro256++ seeded through
//! SplitMix64 (both by Blackman & Vigna, public domain reference algorithms),
//! with uniform and Gaussian draws (the Marsaglia–Tsang ziggurat, 256 layers,
//! tables computed once at start-up).
//!
//! Kept internal so the output for a seed never changes with a dependency
//! upgrade.

/// One SplitMix64 step: advances `state` and returns a well-mixed word.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// xoshiro256++.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
}

/// Ziggurat tables: layer edges `x[0..=256]` (x[0] = V / f(R), x[1] = R,
/// x[256] = 0) and `f[i] = exp(-x[i]^2 / 2)`.
struct Zig {
    x: [f64; 257],
    f: [f64; 257],
}

const ZIG_R: f64 = 3.654_152_885_361_009;
const ZIG_V: f64 = 0.004_928_673_233_99;

fn zig() -> &'static Zig {
    static ZIG: std::sync::OnceLock<Zig> = std::sync::OnceLock::new();
    ZIG.get_or_init(|| {
        let pdf = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; 257];
        x[1] = ZIG_R;
        x[0] = ZIG_V / pdf(ZIG_R);
        for i in 2..256 {
            let arg = (ZIG_V / x[i - 1] + pdf(x[i - 1])).min(1.0);
            x[i] = (-2.0 * arg.ln()).sqrt();
        }
        x[256] = 0.0;
        let mut f = [0.0; 257];
        for i in 0..257 {
            f[i] = pdf(x[i]);
        }
        Zig { x, f }
    })
}

impl Rng {
    /// A generator for `seed` and an independent `stream` number.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut sm = seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03);
        let s = [
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
        ];
        Rng { s }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [a, b).
    #[inline]
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f64()
    }

    /// Uniform in (0, 1] (safe for `ln`).
    #[inline]
    fn open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal N(0, 1) (ziggurat).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let z = zig();
        loop {
            let bits = self.next_u64();
            let i = (bits & 0xff) as usize;
            let u = 2.0 * ((bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)) - 1.0;
            let x = u * z.x[i];
            if x.abs() < z.x[i + 1] {
                return x;
            }
            if i == 0 {
                // the tail beyond R
                let (mut a, mut b) = (1.0f64, 0.0f64);
                while -2.0 * b < a * a {
                    a = self.open01().ln() / ZIG_R;
                    b = self.open01().ln();
                }
                return if u < 0.0 { a - ZIG_R } else { ZIG_R - a };
            }
            if z.f[i + 1] + (z.f[i] - z.f[i + 1]) * self.f64() < (-0.5 * x * x).exp() {
                return x;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream() {
        let mut a = Rng::new(7, 0);
        let mut b = Rng::new(7, 0);
        let mut c = Rng::new(7, 1);
        let xa: Vec<u64> = (0..8).map(|_| a.next_u64()).collect();
        let xb: Vec<u64> = (0..8).map(|_| b.next_u64()).collect();
        let xc: Vec<u64> = (0..8).map(|_| c.next_u64()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
    }

    #[test]
    fn normal_has_unit_variance() {
        let mut r = Rng::new(1, 0);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = r.normal();
            s1 += x;
            s2 += x * x;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "var {var}");
    }

    #[test]
    fn normal_tails_match_gaussian() {
        // P(|x| > 1) = 0.3173, P(|x| > 2) = 0.0455, P(|x| > 3.7) = 0.000216
        let mut r = Rng::new(3, 0);
        let n = 2_000_000;
        let mut c = [0u32; 3];
        for _ in 0..n {
            let x = r.normal().abs();
            for (k, t) in [1.0, 2.0, 3.7].iter().enumerate() {
                if x > *t {
                    c[k] += 1;
                }
            }
        }
        let p: Vec<f64> = c.iter().map(|&k| f64::from(k) / n as f64).collect();
        assert!((p[0] - 0.3173).abs() < 0.002, "{p:?}");
        assert!((p[1] - 0.0455).abs() < 0.0008, "{p:?}");
        assert!((p[2] - 0.000216).abs() < 0.00005, "{p:?}");
    }
}
