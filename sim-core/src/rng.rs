//! Named, seeded random-number streams derived from one master seed.
//!
//! Every consumer of randomness (beacon phases, packet losses, sensor noise,
//! ...) asks [`RngStreams`] for its own generator by name, and optionally by
//! an index such as a vehicle number. Each generator's seed depends only on
//! the master seed, the name and the index, so adding a new consumer, or
//! drawing more numbers in one, never changes what another consumer sees.
//!
//! # Seed derivation
//!
//! All steps are plain 64-bit integer arithmetic written out in this module,
//! so the derived seeds are identical on every platform, compiler and
//! dependency version (no `std` hasher or random state is involved):
//!
//! 1. `h = FNV-1a-64(name bytes)` (offset basis `0xcbf29ce484222325`, prime
//!    `0x100000001b3`).
//! 2. `x = mix(master + G)`, then `x = mix((x ^ h) + G)`, then
//!    `seed = mix((x ^ index) + G)`, where `G = 0x9e3779b97f4a7c15` is the
//!    SplitMix64 increment, `+` wraps, and `mix` is the SplitMix64
//!    finalizer (see [`RngStreams::seed_of`]).
//!
//! The generator for a seed is built by [`RngStreams::rng_from_seed`]: the two
//! next outputs of a SplitMix64 sequence started at `seed` form the 128-bit
//! state of a [`SimRng`] (`Pcg64Mcg`, whose output function is fixed by the
//! PCG specification).

/// The RNG type of every stream: re-export of [`rand_pcg::Pcg64Mcg`]
/// (portable, seedable, fast).
///
/// It implements [`rand::Rng`] (raw `next_u64` and friends) and therefore
/// [`rand::RngExt`] (`random`, `random_range`, ...).
pub type SimRng = rand_pcg::Pcg64Mcg;

/// FNV-1a offset basis (64-bit).
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
/// FNV-1a prime (64-bit).
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;
/// SplitMix64 increment, the 64-bit golden ratio.
const GOLDEN_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// 64-bit FNV-1a hash of `bytes`.
const fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash = FNV_OFFSET;
    let mut i = 0;
    while i < bytes.len() {
        hash ^= bytes[i] as u64;
        hash = hash.wrapping_mul(FNV_PRIME);
        i += 1;
    }
    hash
}

/// The SplitMix64 finalizer (Stafford's "Mix13" variant): a bijection on
/// `u64` with good avalanche behaviour.
const fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Named, seeded substreams derived from one master seed; adding a consumer
/// does not perturb others.
///
/// The value is a cheap `Copy` token: it only holds the master seed, and
/// every call to [`stream`](Self::stream) or
/// [`substream`](Self::substream) builds a fresh generator at the start of
/// its sequence. Keep the returned generator to draw successive numbers.
///
/// ```
/// use sim_core::rand::RngExt;
/// use sim_core::RngStreams;
///
/// let streams = RngStreams::new(42);
/// let mut loss = streams.stream("packet-loss");
/// let mut phase_v3 = streams.substream("beacon-phase", 3);
/// let dropped: bool = loss.random_bool(0.1);
/// let offset_ms: u32 = phase_v3.random_range(0..100);
/// # let _ = (dropped, offset_ms);
///
/// // Same master seed, name and index: same sequence.
/// let mut again = RngStreams::new(42).substream("beacon-phase", 3);
/// assert_eq!(again.random_range(0..100u32), offset_ms);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RngStreams {
    master_seed: u64,
}

impl RngStreams {
    /// Streams derived from `master_seed`.
    pub fn new(master_seed: u64) -> Self {
        RngStreams { master_seed }
    }

    /// The master seed these streams derive from.
    pub fn master_seed(&self) -> u64 {
        self.master_seed
    }

    /// The generator of stream `name`; the same as `substream(name, 0)`.
    pub fn stream(&self, name: &str) -> SimRng {
        self.substream(name, 0)
    }

    /// The generator of substream `index` of stream `name`, e.g.
    /// `("beacon-phase", vehicle)`.
    pub fn substream(&self, name: &str, index: u64) -> SimRng {
        Self::rng_from_seed(self.seed_of(name, index))
    }

    /// The derived 64-bit seed of substream `index` of stream `name`.
    ///
    /// Useful for logging: [`RngStreams::rng_from_seed`] rebuilds the same
    /// generator from it.
    pub fn seed_of(&self, name: &str, index: u64) -> u64 {
        let name_hash = fnv1a64(name.as_bytes());
        let x = mix(self.master_seed.wrapping_add(GOLDEN_GAMMA));
        let x = mix((x ^ name_hash).wrapping_add(GOLDEN_GAMMA));
        mix((x ^ index).wrapping_add(GOLDEN_GAMMA))
    }

    /// The generator for a derived 64-bit `seed`.
    ///
    /// The 128-bit PCG state is the next two outputs of a SplitMix64
    /// sequence started at `seed` (low word first); `Pcg64Mcg` then forces
    /// the state odd, as its multiplicative generator requires.
    pub fn rng_from_seed(seed: u64) -> SimRng {
        let lo = mix(seed.wrapping_add(GOLDEN_GAMMA));
        let hi = mix(seed.wrapping_add(GOLDEN_GAMMA.wrapping_mul(2)));
        SimRng::new((u128::from(hi) << 64) | u128::from(lo))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    fn first_u64s(mut rng: SimRng, n: usize) -> Vec<u64> {
        (0..n).map(|_| rng.next_u64()).collect()
    }

    #[test]
    fn fnv1a64_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn splitmix64_reference_values() {
        // The SplitMix64 sequence seeded with 0 starts with these outputs
        // (state advanced by the golden gamma before each `mix`).
        assert_eq!(mix(GOLDEN_GAMMA), 0xe220_a839_7b1d_cdaf);
        assert_eq!(mix(GOLDEN_GAMMA.wrapping_mul(2)), 0x6e78_9e6a_a1b9_65f4);
    }

    #[test]
    fn same_inputs_same_sequence() {
        let a = RngStreams::new(7).substream("noise", 2);
        let b = RngStreams::new(7).substream("noise", 2);
        assert_eq!(first_u64s(a, 64), first_u64s(b, 64));
        assert_eq!(
            first_u64s(RngStreams::new(7).stream("noise"), 8),
            first_u64s(RngStreams::new(7).substream("noise", 0), 8)
        );
        assert_eq!(
            first_u64s(RngStreams::new(7).substream("noise", 2), 8),
            first_u64s(
                RngStreams::rng_from_seed(RngStreams::new(7).seed_of("noise", 2)),
                8
            )
        );
    }

    #[test]
    fn different_names_indices_and_masters_differ() {
        let s = RngStreams::new(7);
        let base = first_u64s(s.substream("noise", 2), 4);
        assert_ne!(base, first_u64s(s.substream("noisy", 2), 4));
        assert_ne!(base, first_u64s(s.substream("noise", 3), 4));
        assert_ne!(
            base,
            first_u64s(RngStreams::new(8).substream("noise", 2), 4)
        );

        // No seed collisions across a grid of names and indices.
        let mut seeds = std::collections::HashSet::new();
        for name in ["beacon-phase", "packet-loss", "sensor-noise", "", "a", "b"] {
            for index in 0..200 {
                assert!(seeds.insert(s.seed_of(name, index)), "{name}/{index}");
            }
        }
    }

    #[test]
    fn adding_a_stream_does_not_perturb_others() {
        let streams = RngStreams::new(2024);
        let mut alone = streams.stream("packet-loss");
        let expected: Vec<u64> = (0..16).map(|_| alone.next_u64()).collect();

        // Interleave draws from a newly introduced consumer.
        let mut loss = streams.stream("packet-loss");
        let mut newcomer = streams.substream("new-feature", 5);
        let mut got = Vec::new();
        for _ in 0..16 {
            let _ = newcomer.next_u64();
            got.push(loss.next_u64());
            let _ = newcomer.next_u64();
        }
        assert_eq!(got, expected);
    }

    #[test]
    fn master_seed_is_kept() {
        assert_eq!(RngStreams::new(99).master_seed(), 99);
        assert_eq!(RngStreams::new(99), RngStreams::new(99));
    }

    /// The first three outputs of `RngStreams::new(1).stream("beacon-phase")`.
    ///
    /// These pin the whole derivation (FNV-1a, SplitMix64 steps, PCG state
    /// layout and `Pcg64Mcg` output). They must only change on purpose, as
    /// that changes every seeded result of the simulator. To re-mint after a
    /// deliberate change, run
    /// `cargo test -p sim-core -- --ignored --nocapture print_golden`
    /// and paste the printed values here. (These were also checked against an
    /// independent re-implementation of the documented derivation.)
    const GOLDEN_BEACON_PHASE: [u64; 3] = [
        0x2209_6eb2_94a5_7ffa,
        0x16d6_dbaf_4f9b_7b8a,
        0xc0ab_a8d5_c1e0_d99a,
    ];

    #[test]
    fn golden_beacon_phase_stream() {
        assert_eq!(
            RngStreams::new(1).seed_of("beacon-phase", 0),
            0xce4e_3c5e_e9cf_70b2
        );
        let got = first_u64s(RngStreams::new(1).stream("beacon-phase"), 3);
        assert_eq!(got, GOLDEN_BEACON_PHASE);
    }

    #[test]
    #[ignore = "prints the golden values; run with --ignored --nocapture print_golden"]
    fn print_golden() {
        let got = first_u64s(RngStreams::new(1).stream("beacon-phase"), 3);
        println!(
            "seed_of(1, \"beacon-phase\", 0) = {:#018x}",
            RngStreams::new(1).seed_of("beacon-phase", 0)
        );
        println!("const GOLDEN_BEACON_PHASE: [u64; 3] = [");
        for v in got {
            println!("    {v:#018x},");
        }
        println!("];");
    }
}
