//! Quasi-random start points: a Sobol sequence with a seeded random digital shift, and the
//! SplitMix64 generator that draws the shift.
//!
//! The Sobol sequence (Sobol' 1967) in base 2 with the Gray-code ordering of Antonov and
//! Saleev (1979); direction numbers from Joe and Kuo, "Constructing Sobol sequences with better
//! two-dimensional projections", SIAM J. Sci. Comput. 30 (2008), file new-joe-kuo-6.21201,
//! dimensions 2–16 (dimension 1 is van der Corput's). The first [`MAX_DIMENSIONS`] dimensions
//! are enough for suspension design (a handful of stiffnesses and dampings at a time).
//!
//! A digital shift (every point XOR one random 32-bit word per dimension, drawn from the seed)
//! keeps the net structure of the sequence, moves the first point off the origin, and makes
//! different seeds give different, equally well spread point sets.

/// Dimensions the built-in direction numbers cover.
pub const MAX_DIMENSIONS: usize = 16;

/// `(s, a, m_1..m_s)` of dimensions 2..=16: degree of the primitive polynomial, its inner
/// coefficients as bits, and the initial odd direction integers (Joe–Kuo new-joe-kuo-6.21201).
const JOE_KUO: [(u32, u32, &[u32]); MAX_DIMENSIONS - 1] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
    (5, 14, &[1, 3, 5, 5, 31]),
    (6, 1, &[1, 3, 3, 9, 7, 49]),
    (6, 13, &[1, 1, 1, 15, 21, 21]),
    (6, 16, &[1, 3, 1, 13, 27, 49]),
];

const BITS: usize = 32;

/// SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number generators",
/// OOPSLA 2014; the constants of Vigna's reference implementation).
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// A (digitally shifted) Sobol sequence in `[0, 1)^d`.
#[derive(Clone, Debug)]
pub struct Sobol {
    /// `directions[j][k]`: direction number v_k of dimension j, as a 32-bit fraction.
    directions: Vec<[u32; BITS]>,
    shift: Vec<u32>,
    /// The current point (before the shift), as 32-bit fractions.
    x: Vec<u32>,
    /// Index of the next point.
    index: u64,
}

impl Sobol {
    /// The unshifted sequence; `None` when `dimensions` is 0 or above [`MAX_DIMENSIONS`].
    pub fn new(dimensions: usize) -> Option<Sobol> {
        if dimensions == 0 || dimensions > MAX_DIMENSIONS {
            return None;
        }
        let mut directions = Vec::with_capacity(dimensions);
        let mut first = [0u32; BITS];
        for (k, v) in first.iter_mut().enumerate() {
            *v = 1 << (BITS - 1 - k);
        }
        directions.push(first);
        for &(s, a, m) in JOE_KUO.iter().take(dimensions - 1) {
            let s = s as usize;
            let mut v = [0u32; BITS];
            for k in 0..BITS {
                v[k] = if k < s {
                    m[k] << (BITS - 1 - k)
                } else {
                    // v_k = v_{k−s} ⊕ (v_{k−s} >> s) ⊕ Σ_{l=1}^{s−1} a_l v_{k−l}, a_l the bits of
                    // a from the most significant (Bratley and Fox 1988, eq. 2).
                    let mut x = v[k - s] ^ (v[k - s] >> s);
                    for l in 1..s {
                        if (a >> (s - 1 - l)) & 1 == 1 {
                            x ^= v[k - l];
                        }
                    }
                    x
                };
            }
            directions.push(v);
        }
        Some(Sobol { directions, shift: vec![0; dimensions], x: vec![0; dimensions], index: 0 })
    }

    /// The sequence with a digital shift drawn from `seed`.
    pub fn shifted(dimensions: usize, seed: u64) -> Option<Sobol> {
        let mut s = Sobol::new(dimensions)?;
        let mut rng = SplitMix64::new(seed);
        for w in &mut s.shift {
            *w = (rng.next_u64() >> 32) as u32;
        }
        Some(s)
    }

    pub fn dimensions(&self) -> usize {
        self.directions.len()
    }

    /// The next point as 32-bit fractions (point i is `x_i ⊕ shift`, x_0 = 0).
    pub fn next_bits(&mut self) -> Vec<u32> {
        let out = self.x.iter().zip(&self.shift).map(|(x, s)| x ^ s).collect();
        // Gray code: x_{i+1} = x_i ⊕ v_c, c the number of trailing ones of i. The sequence has
        // 2³² points; it wraps around after that (far beyond any number of starts).
        let c = (self.index.trailing_ones() as usize).min(BITS - 1);
        for (x, v) in self.x.iter_mut().zip(&self.directions) {
            *x ^= v[c];
        }
        self.index += 1;
        out
    }

    /// The next point in `[0, 1)^d`.
    pub fn next_point(&mut self) -> Vec<f64> {
        self.next_bits().into_iter().map(|b| f64::from(b) / 4_294_967_296.0).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unshifted_points_match_the_joe_kuo_reference() {
        // Reference: scipy.stats.qmc.Sobol(d=16, scramble=False, bits=32) (Joe–Kuo direction
        // numbers), points 0–7, 21 and 31, times 2³². Integers, so exact equality.
        let expected: [(usize, [u32; 16]); 4] = [
            (
                4,
                [
                    1610612736, 1610612736, 2684354560, 3758096384, 1610612736, 536870912, 1610612736, 3758096384,
                    3758096384, 2684354560, 3758096384, 1610612736, 1610612736, 2684354560, 1610612736, 3758096384,
                ],
            ),
            (
                7,
                [
                    536870912, 2684354560, 1610612736, 536870912, 536870912, 1610612736, 2684354560, 2684354560,
                    2684354560, 3758096384, 2684354560, 536870912, 2684354560, 1610612736, 536870912, 536870912,
                ],
            ),
            (
                21,
                [
                    4160749568, 2550136832, 1476395008, 3355443200, 2818572288, 1476395008, 1744830464, 3087007744,
                    402653184, 134217728, 2013265920, 2281701376, 1207959552, 2281701376, 3087007744, 1744830464,
                ],
            ),
            (
                31,
                [
                    134217728, 2281701376, 3892314112, 4160749568, 4160749568, 3355443200, 1476395008, 2281701376,
                    671088640, 2550136832, 134217728, 1476395008, 4160749568, 939524096, 2818572288, 3623878656,
                ],
            ),
        ];
        let mut s = Sobol::new(16).unwrap();
        let points: Vec<Vec<u32>> = (0..32).map(|_| s.next_bits()).collect();
        assert!(points[0].iter().all(|&x| x == 0));
        assert!(points[1].iter().all(|&x| x == 1 << 31));
        for (i, row) in expected {
            assert_eq!(points[i], row, "point {i}");
        }
    }

    #[test]
    fn every_dyadic_box_of_a_projection_holds_one_point() {
        // Sobol's property (a (0, m, 2)-net in the first two dimensions): the first 2^m points
        // put exactly one point in each of the 2^m boxes [i/2^a, (i+1)/2^a) × [j/2^b, ...)
        // with a + b = m. The digital shift permutes the boxes, so it holds after shifting.
        let m = 6;
        for seed in [0, 42] {
            let mut s = Sobol::shifted(2, seed).unwrap();
            let pts: Vec<Vec<u32>> = (0..1 << m).map(|_| s.next_bits()).collect();
            for a in 0..=m {
                let b = m - a;
                let mut count = vec![0; 1 << m];
                for p in &pts {
                    let i = if a == 0 { 0 } else { (p[0] >> (32 - a)) as usize };
                    let j = if b == 0 { 0 } else { (p[1] >> (32 - b)) as usize };
                    count[(i << b) | j] += 1;
                }
                assert!(count.iter().all(|&c| c == 1), "seed {seed}, a = {a}");
            }
        }
    }

    #[test]
    fn splitmix64_matches_the_reference_output() {
        // Vigna's splitmix64.c seeded with 1234567; the two values were reproduced by an
        // independent Python transcription (arbitrary-precision integers masked to 64 bits).
        let mut r = SplitMix64::new(1234567);
        assert_eq!(r.next_u64(), 6457827717110365317);
        assert_eq!(r.next_u64(), 3203168211198807973);
    }

    #[test]
    fn dimension_limits() {
        assert!(Sobol::new(0).is_none());
        assert!(Sobol::new(MAX_DIMENSIONS + 1).is_none());
        assert_eq!(Sobol::shifted(3, 7).unwrap().dimensions(), 3);
    }
}
