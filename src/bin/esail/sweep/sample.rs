//! Latin-hypercube samples from a fixed generator, so that a seed gives the same plan on every
//! machine and with every version of esail (a general-purpose crate's generators do not
//! promise stable streams across versions).

/// SplitMix64 (Steele, Lea, Flood 2014): a small generator with a full 2^64 period.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), 53 bits.
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in 0..n (n >= 1), by rejection so that no value is favoured.
    fn below(&mut self, n: usize) -> usize {
        let n = n as u64;
        let zone = u64::MAX - u64::MAX % n;
        loop {
            let x = self.next_u64();
            if x < zone {
                return (x % n) as usize;
            }
        }
    }
}

/// `n` points in `ranges.len()` dimensions: in each dimension every one of the `n` equal
/// strata of `[lo, hi]` holds exactly one point, placed uniformly within it. Row `i` is
/// sample `i`.
pub fn latin_hypercube(n: usize, ranges: &[(f64, f64)], seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64(seed);
    let mut points = vec![Vec::with_capacity(ranges.len()); n];
    for &(lo, hi) in ranges {
        // A Fisher-Yates shuffle of the strata.
        let mut strata: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            strata.swap(i, rng.below(i + 1));
        }
        for (point, stratum) in points.iter_mut().zip(strata) {
            let u = (stratum as f64 + rng.uniform()) / n as f64;
            point.push((lo + (hi - lo) * u).clamp(lo, hi));
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latin_hypercube_puts_one_sample_in_every_stratum() {
        let ranges = [(0.1, 0.3), (-2.0, 5.0), (4.0, 4.0)];
        let n = 16;
        let pts = latin_hypercube(n, &ranges, 7);
        assert_eq!(pts.len(), n);
        for (k, &(lo, hi)) in ranges.iter().enumerate() {
            let mut seen = vec![false; n];
            for p in &pts {
                assert!((lo..=hi).contains(&p[k]), "{} outside [{lo}, {hi}]", p[k]);
                if hi > lo {
                    let stratum = (((p[k] - lo) / (hi - lo)) * n as f64).floor() as usize;
                    seen[stratum.min(n - 1)] = true;
                }
            }
            assert!(hi == lo || seen.iter().all(|&x| x), "key {k}: {seen:?}");
        }
        assert_eq!(pts, latin_hypercube(n, &ranges, 7));
        assert_ne!(pts, latin_hypercube(n, &ranges, 8));
    }
}
