//! The simulated cameras' randomness: a counter-based generator and precomputed tables.
//!
//! Every random decision of a frame is a function of `(camera seed, frame number, pixel or
//! row)`: SplitMix64's output for that counter (the finaliser of Steele, Lea & Flood 2014,
//! which passes BigCrush), so a frame needs no sequential state and the same seed renders
//! the same frames. The Gaussian depth noise and the colour noise come from tables of
//! precomputed samples in random order ([`NormalTable`], [`ColourNoiseTable`]): each image
//! row reads a window of consecutive entries starting at a random offset drawn for that
//! row of that frame, so the per-pixel loop reads its samples in order (the compiler can
//! vectorise it) and draws no random number of its own.

/// SplitMix64's increment (the golden ratio in 64-bit fixed point).
const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// The Gaussian table holds `2^NORMAL_BITS` distinct samples.
pub const NORMAL_BITS: u32 = 18;
/// The colour-noise table holds `2^COLOUR_BITS` distinct samples.
pub const COLOUR_BITS: u32 = 18;

/// SplitMix64's output function: a bijective mix of 64 bits.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The key of frame `frame` of a camera seeded `seed`: what pixel counters are added to.
pub fn frame_key(seed: u64, frame: u64) -> u64 {
    mix64(seed ^ mix64(frame.wrapping_add(1).wrapping_mul(GOLDEN)))
}

/// The 64 random bits of pixel `pixel` in the frame whose key is `key` (SplitMix64's
/// `pixel`-th output from state `key`).
#[inline]
pub fn pixel_bits(key: u64, pixel: usize) -> u64 {
    mix64(key.wrapping_add((pixel as u64).wrapping_add(1).wrapping_mul(GOLDEN)))
}

/// `2^NORMAL_BITS` standard normal samples in random order: the quantiles at the cell
/// centres `(k + 0.5) / N`, rescaled so their variance is exactly 1 (the cells cut the
/// tails at about 4.8 sigma), shuffled by SplitMix64 with a fixed seed, then the first
/// `window` repeated at the end so any window of that length from an offset below `N` is
/// one slice.
#[derive(Debug, Clone)]
pub struct NormalTable {
    values: Vec<f32>,
}

impl NormalTable {
    /// Builds the table for windows of up to `window` samples (a quarter of a million
    /// inverse-CDF evaluations; once per camera).
    pub fn new(window: usize) -> NormalTable {
        let n = 1usize << NORMAL_BITS;
        let raw: Vec<f64> = (0..n)
            .map(|k| inverse_normal_cdf((k as f64 + 0.5) / n as f64))
            .collect();
        // Symmetric cells: the mean is 0 to rounding; rescale to unit variance.
        let variance = raw.iter().map(|x| x * x).sum::<f64>() / n as f64;
        let scale = 1.0 / variance.sqrt();
        let values = raw.iter().map(|x| (x * scale) as f32).collect();
        NormalTable {
            values: shuffled_and_wrapped(values, 0x6e6f_726d_616c, window),
        }
    }

    /// `len` consecutive samples from `offset` (taken modulo `N`); shorter if `len`
    /// exceeds the window the table was built for.
    #[inline]
    pub fn window(&self, offset: u64, len: usize) -> &[f32] {
        let start = (offset & ((1 << NORMAL_BITS) - 1)) as usize;
        let end = (start + len).min(self.values.len());
        self.values.get(start..end).unwrap_or(&[])
    }

    /// The `N` distinct samples.
    pub fn distinct(&self) -> &[f32] {
        &self.values[..1 << NORMAL_BITS]
    }
}

/// `values` in random order (Fisher–Yates driven by SplitMix64 from `seed`), then its
/// first `window` entries appended.
fn shuffled_and_wrapped(mut values: Vec<f32>, seed: u64, window: usize) -> Vec<f32> {
    let key = frame_key(seed, 0);
    for i in (1..values.len()).rev() {
        // Multiply-shift: an index in 0..=i from 64 uniform bits.
        let j = ((u128::from(pixel_bits(key, i)) * (i as u128 + 1)) >> 64) as usize;
        values.swap(i, j);
    }
    let head: Vec<f32> = values.iter().cycle().take(window).copied().collect();
    values.extend(head);
    values
}

/// The standard normal quantile of `p` in (0, 1): Acklam's rational approximation
/// (relative error below 1.2e-9), ample for a table of 16 k cells.
pub fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const LOW: f64 = 0.024_25;
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// `2^COLOUR_BITS` colour-noise samples in random order (wrapped like [`NormalTable`]'s),
/// each triangular on `[-sigma sqrt 6, sigma sqrt 6]` (the sum of two uniform bytes),
/// standard deviation `sigma` 8-bit units. A row of an RGB image reads three per pixel.
#[derive(Debug, Clone)]
pub struct ColourNoiseTable {
    values: Vec<f32>,
}

impl ColourNoiseTable {
    /// The table for a standard deviation of `sigma` units (0: all zero), for windows of
    /// up to `window` samples.
    pub fn new(sigma: f32, window: usize) -> ColourNoiseTable {
        // Two uniform bytes summed: standard deviation 255 / sqrt 6.
        let scale = sigma / (255.0 / 6f32.sqrt());
        let key = frame_key(0x636f_6c6f_7572, 0);
        let values = (0..1usize << COLOUR_BITS)
            .map(|i| {
                let bits = pixel_bits(key, i);
                ((bits & 0xff) as f32 + ((bits >> 8) & 0xff) as f32 - 255.0) * scale
            })
            .collect();
        ColourNoiseTable {
            values: shuffled_and_wrapped(values, 0x7368_7566, window),
        }
    }

    /// `len` consecutive samples from `offset` (taken modulo `N`), as
    /// [`NormalTable::window`].
    #[inline]
    pub fn window(&self, offset: u64, len: usize) -> &[f32] {
        let start = (offset & ((1 << COLOUR_BITS) - 1)) as usize;
        let end = (start + len).min(self.values.len());
        self.values.get(start..end).unwrap_or(&[])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_table_is_a_standard_normal() {
        let table = NormalTable::new(640);
        let v = table.distinct();
        let n = v.len() as f64;
        let mean = v.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
        let var = v.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 1e-6, "mean {mean}");
        assert!((var - 1.0).abs() < 1e-5, "variance {var}");
        // In random order: neighbours are uncorrelated.
        let lag1 = v.windows(2).map(|w| f64::from(w[0] * w[1])).sum::<f64>() / n;
        assert!(lag1.abs() < 0.01, "lag-1 correlation {lag1}");
        // Wrapped: a window from the last offset continues at the start.
        assert_eq!(table.window((1 << NORMAL_BITS) - 1, 3)[1..], v[..2]);
        assert_eq!(table.window(5, 640).len(), 640);
        // Shape: 68.3 % within one sigma, 95.4 % within two.
        let within = |s: f32| v.iter().filter(|x| x.abs() < s).count() as f64 / n;
        assert!((within(1.0) - 0.6827).abs() < 0.002, "{}", within(1.0));
        assert!((within(2.0) - 0.9545).abs() < 0.002, "{}", within(2.0));
        assert!((inverse_normal_cdf(0.975) - 1.959_964).abs() < 1e-6);
        assert!((inverse_normal_cdf(0.001) + 3.090_232).abs() < 1e-6);
    }

    #[test]
    fn pixel_bits_are_uniform_and_keyed() {
        let key = frame_key(7, 3);
        assert_ne!(key, frame_key(7, 4));
        assert_ne!(key, frame_key(8, 3));
        // Each of the 64 bits is set about half the time over 100 k pixels.
        let n = 100_000;
        let mut ones = [0u32; 64];
        for i in 0..n {
            let b = pixel_bits(key, i);
            for (k, o) in ones.iter_mut().enumerate() {
                *o += ((b >> k) & 1) as u32;
            }
        }
        for (k, &o) in ones.iter().enumerate() {
            let share = f64::from(o) / n as f64;
            assert!((share - 0.5).abs() < 0.01, "bit {k}: {share}");
        }
    }

    #[test]
    fn colour_noise_has_its_sigma() {
        let table = ColourNoiseTable::new(2.0, 1920);
        let all = &table.values[..1 << COLOUR_BITS];
        let n = all.len() as f32;
        let mean = all.iter().sum::<f32>() / n;
        let sd = (all.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / n).sqrt();
        assert!(mean.abs() < 0.1 && (sd - 2.0).abs() < 0.1, "{mean} {sd}");
        assert!(
            ColourNoiseTable::new(0.0, 3)
                .values
                .iter()
                .all(|&x| x == 0.0)
        );
    }
}
