//! The one generator of the optimisers: `rand_xoshiro`'s xoshiro256**
//! seeded by SplitMix64 (the same seed gives the same run on every machine),
//! behind the helpers the optimisers use. Independent streams of one seed
//! (an adapter's own moves and the argmin solver it drives) come from
//! xoshiro's jump function, so they never overlap.

use rand_xoshiro::Xoshiro256StarStar;
use rand_xoshiro::rand_core::{RngCore, SeedableRng};

/// The optimisers' generator.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng(Xoshiro256StarStar);

impl Rng {
    /// Seed from one number.
    pub fn new(seed: u64) -> Self {
        Rng(Xoshiro256StarStar::seed_from_u64(seed))
    }

    /// Stream `k` of `seed`: the generator of `seed` advanced by k jumps of
    /// 2^128 draws (stream 0 is [`Rng::new`]).
    pub fn stream(seed: u64, k: usize) -> Self {
        let mut g = Xoshiro256StarStar::seed_from_u64(seed);
        for _ in 0..k {
            g.jump();
        }
        Rng(g)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform integer in [0, n).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.uniform() * n as f64) as usize).min(n.saturating_sub(1))
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(f64::MIN_POSITIVE);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// So that argmin's solvers draw from the same kind of generator.
impl RngCore for Rng {
    fn next_u32(&mut self) -> u32 {
        self.0.next_u32()
    }
    fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn fill_bytes(&mut self, dst: &mut [u8]) {
        self.0.fill_bytes(dst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The generator handopt carried before it used `rand_xoshiro`
    /// (xoshiro256**, SplitMix64 seeding), verbatim: runs made with it
    /// replay bit for bit.
    struct Old([u64; 4]);

    impl Old {
        fn new(seed: u64) -> Self {
            let mut x = seed;
            let mut next = || {
                x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = x;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                z ^ (z >> 31)
            };
            Old([next(), next(), next(), next()])
        }
        fn next_u64(&mut self) -> u64 {
            let s = &mut self.0;
            let r = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
            let t = s[1] << 17;
            s[2] ^= s[0];
            s[3] ^= s[1];
            s[1] ^= s[2];
            s[0] ^= s[3];
            s[2] ^= t;
            s[3] = s[3].rotate_left(45);
            r
        }
    }

    #[test]
    fn the_stream_is_bit_identical_to_the_generator_it_replaced() {
        for seed in [0, 1, 2, 7, 42, u64::MAX] {
            let (mut a, mut b) = (Rng::new(seed), Old::new(seed));
            for _ in 0..10_000 {
                assert_eq!(a.next_u64(), b.next_u64(), "seed {seed}");
            }
        }
    }

    #[test]
    fn deterministic_uniform_and_streams_differ() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let xs: Vec<f64> = (0..1000).map(|_| a.uniform()).collect();
        let ys: Vec<f64> = (0..1000).map(|_| b.uniform()).collect();
        assert_eq!(xs, ys);
        let mean = xs.iter().sum::<f64>() / 1000.0;
        assert!((mean - 0.5).abs() < 0.05);
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        assert_eq!(Rng::stream(7, 0), Rng::new(7));
        assert_ne!(Rng::stream(7, 1).next_u64(), Rng::new(7).next_u64());
    }
}
