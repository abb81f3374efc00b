//! Small seeded pseudo-random generator: xoshiro256** (Blackman & Vigna 2018) seeded through
//! SplitMix64 (Steele, Lea & Flood 2014), as recommended by the xoshiro authors.
//!
//! Hand-written so that every design and bootstrap depends only on the seed, never on a
//! dependency's version or on thread count. Used for Latin hypercubes, Morris trajectories and
//! bootstrap resampling.

/// SplitMix64: a 64-bit generator used here only to expand a `u64` seed into xoshiro state.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// Starts the generator at `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// Next 64-bit output.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// xoshiro256**: the generator behind every random draw of this crate.
#[derive(Debug, Clone)]
pub struct Xoshiro256StarStar {
    s: [u64; 4],
}

impl Xoshiro256StarStar {
    /// Seeds the state with four consecutive SplitMix64 outputs from `seed`. Four consecutive
    /// SplitMix64 outputs are never all zero, so the state is always valid.
    pub fn seed_from_u64(seed: u64) -> Self {
        let mut sm = SplitMix64::new(seed);
        Self { s: [sm.next_u64(), sm.next_u64(), sm.next_u64(), sm.next_u64()] }
    }

    /// Next 64-bit output.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform draw in [0, 1) with 53 random bits (the top bits of [`Self::next_u64`]).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Unbiased uniform integer in `0..n` (Lemire 2019, multiply-and-reject).
    ///
    /// # Panics
    /// If `n == 0`.
    pub fn below(&mut self, n: u64) -> u64 {
        assert!(n > 0, "below(0) has no valid result");
        let mut m = u128::from(self.next_u64()) * u128::from(n);
        if (m as u64) < n {
            let threshold = n.wrapping_neg() % n;
            while (m as u64) < threshold {
                m = u128::from(self.next_u64()) * u128::from(n);
            }
        }
        (m >> 64) as u64
    }

    /// Uniform index in `0..n` for slice positions; see [`Self::below`].
    pub fn index(&mut self, n: usize) -> usize {
        self.below(n as u64) as usize
    }

    /// Fisher–Yates shuffle, drawing from the top index down.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = self.index(i + 1);
            items.swap(i, j);
        }
    }
}

/// MT19937 (Matsumoto & Nishimura 1998) as numpy's legacy `RandomState` uses it: the 32-bit
/// Mersenne Twister seeded by `init_genrand`, i.e. `numpy.random.seed(seed)`.
///
/// Only [`crate::delta_analyze`] draws from it, to reproduce the resampling stream of SALib's
/// `delta.analyze(..., seed=seed)`, whose point estimates are themselves averages over random
/// resamples drawn from numpy's global generator.
#[derive(Debug, Clone)]
pub struct Mt19937 {
    state: Box<[u32; 624]>,
    pos: usize,
}

impl Mt19937 {
    /// The state `numpy.random.seed(seed)` sets (Knuth's multiplier 1812433253).
    pub fn new(seed: u32) -> Self {
        let mut state = Box::new([0u32; 624]);
        state[0] = seed;
        for i in 1..624 {
            let prev = state[i - 1];
            state[i] = 1_812_433_253u32.wrapping_mul(prev ^ (prev >> 30)).wrapping_add(i as u32);
        }
        Self { state, pos: 624 }
    }

    fn twist(&mut self) {
        let mt = &mut self.state;
        for i in 0..624 {
            let y = (mt[i] & 0x8000_0000) | (mt[(i + 1) % 624] & 0x7fff_ffff);
            let mag = if y & 1 == 1 { 0x9908_b0df } else { 0 };
            mt[i] = mt[(i + 397) % 624] ^ (y >> 1) ^ mag;
        }
        self.pos = 0;
    }

    /// Next tempered 32-bit output (`genrand_int32`).
    pub fn next_u32(&mut self) -> u32 {
        if self.pos >= 624 {
            self.twist();
        }
        let mut y = self.state[self.pos];
        self.pos += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^ (y >> 18)
    }

    /// Uniform integer in `0..n` as numpy's legacy `RandomState.randint(n)` (and
    /// `choice(n)`) draws it for `n ≤ 2^32`: masked rejection sampling on 32-bit outputs,
    /// with the mask the smallest `2^k − 1 ≥ n − 1`.
    ///
    /// # Panics
    /// If `n == 0` or `n > 2^32`.
    pub fn randint(&mut self, n: u64) -> u64 {
        assert!(n > 0 && n <= 1 << 32, "randint({n}) is outside 1..=2^32");
        let rng = (n - 1) as u32;
        if rng == 0 {
            return 0;
        }
        if rng == u32::MAX {
            return u64::from(self.next_u32());
        }
        let mask = u32::MAX >> rng.leading_zeros();
        loop {
            let v = self.next_u32() & mask;
            if v <= rng {
                return u64::from(v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_published_outputs() {
        // Outputs of the reference splitmix64.c (Vigna) from seed 1234567, and from seed 0.
        let mut sm = SplitMix64::new(1_234_567);
        let expected =
            [6457827717110365317, 3203168211198807973, 9817491932198370423, 4593380528125082431, 16408922859458223821];
        for e in expected {
            assert_eq!(sm.next_u64(), e);
        }
        let mut sm = SplitMix64::new(0);
        for e in [0xE220_A839_7B1D_CDAF, 0x6E78_9E6A_A1B9_65F4, 0x06C4_5D18_8009_454F, 0xF88B_B8A8_724C_81EC] {
            assert_eq!(sm.next_u64(), e);
        }
    }

    #[test]
    fn xoshiro256starstar_matches_reference_from_state_1_2_3_4() {
        // Produced by the reference xoshiro256starstar.c; the same vector is the reference test
        // of the rand_xoshiro crate.
        let mut rng = Xoshiro256StarStar { s: [1, 2, 3, 4] };
        let expected = [
            11520,
            0,
            1509978240,
            1215971899390074240,
            1216172134540287360,
            607988272756665600,
            16172922978634559625,
            8476171486693032832,
            10595114339597558777,
            2904607092377533576,
        ];
        for e in expected {
            assert_eq!(rng.next_u64(), e);
        }
    }

    #[test]
    fn seeding_uses_four_splitmix_outputs() {
        let mut sm = SplitMix64::new(42);
        let rng = Xoshiro256StarStar::seed_from_u64(42);
        assert_eq!(rng.s, [sm.next_u64(), sm.next_u64(), sm.next_u64(), sm.next_u64()]);
    }

    #[test]
    fn below_is_in_range_and_roughly_uniform() {
        let mut rng = Xoshiro256StarStar::seed_from_u64(7);
        let mut counts = [0usize; 7];
        for _ in 0..70_000 {
            counts[rng.index(7)] += 1;
        }
        for c in counts {
            assert!((9_500..10_500).contains(&c), "{counts:?}");
        }
        assert_eq!(rng.below(1), 0);
    }

    #[test]
    fn next_f64_is_in_unit_interval() {
        let mut rng = Xoshiro256StarStar::seed_from_u64(1);
        let mut sum = 0.0;
        for _ in 0..10_000 {
            let u = rng.next_f64();
            assert!((0.0..1.0).contains(&u));
            sum += u;
        }
        assert!((sum / 10_000.0 - 0.5).abs() < 0.01);
    }

    #[test]
    fn mt19937_matches_the_reference_and_numpy() {
        // First outputs of mt19937ar.c's init_genrand(5489), the generator's default seed.
        let mut mt = Mt19937::new(5489);
        for e in [3499211612u32, 581869302, 3890346734, 3586334585, 545404204] {
            assert_eq!(mt.next_u32(), e);
        }
        // numpy.random.seed(seed); numpy.random.randint(high, size=len(draws)), numpy 2.4.6, as
        // written by tests/python/make_gsa_references.py.
        const TABLE: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/numpy_legacy_randint.csv"));
        let mut checked = 0;
        for line in TABLE.lines().filter(|l| !l.starts_with('#') && !l.starts_with("seed")) {
            let f: Vec<&str> = line.split(',').collect();
            let (seed, high): (u32, u64) = (f[0].parse().unwrap(), f[1].parse().unwrap());
            let mut mt = Mt19937::new(seed);
            for (k, want) in f[2].split(' ').enumerate() {
                assert_eq!(mt.randint(high), want.parse::<u64>().unwrap(), "seed {seed}, high {high}, draw {k}");
            }
            checked += 1;
        }
        assert!(checked >= 6);
    }

    #[test]
    fn shuffle_is_a_permutation() {
        let mut rng = Xoshiro256StarStar::seed_from_u64(3);
        let mut v: Vec<usize> = (0..50).collect();
        rng.shuffle(&mut v);
        assert_ne!(v, (0..50).collect::<Vec<_>>());
        v.sort_unstable();
        assert_eq!(v, (0..50).collect::<Vec<_>>());
    }
}
