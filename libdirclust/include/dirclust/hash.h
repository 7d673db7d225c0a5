// Counter-based random numbers: SplitMix64 (Steele, Lea and Flood 2014), as a hash and as a
// generator, so that every sample's numbers depend only on its key and the seed, never on
// threads or order. One implementation for dirclust's libraries (the solver, the final
// gather, rendering, the Monte Carlo reference); not a stable API.
#pragma once

#include <cstdint>

namespace dirclust::detail {

/// SplitMix64's increment: the odd integer nearest 2^64 / φ.
constexpr uint64_t kGoldenGamma = 0x9E3779B97F4A7C15ull;

/// SplitMix64's finaliser: a bijection of 64-bit words that mixes every input bit into
/// every output bit.
inline uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/// SplitMix64's output for state x: the increment, then the finaliser.
inline uint64_t splitmix64(uint64_t x) { return mix64(x + kGoldenGamma); }

/// A key for (a, b) under `seed`; distinct inputs give independent-looking keys.
inline uint64_t hashKey(uint64_t seed, uint64_t a, uint64_t b = 0) {
    return splitmix64(splitmix64(splitmix64(seed) ^ a) ^ (b * 0xD6E8FEB86659FD93ull));
}

/// Uniform double in [0,1) from the top 53 bits of a hash.
inline double unitFromHash(uint64_t h) { return double(h >> 11) * (1.0 / 9007199254740992.0); }

/// The SplitMix64 generator: each draw advances the state by the increment and returns
/// its finalised value.
struct SplitMix64 {
    uint64_t state;
    explicit SplitMix64(uint64_t seed) : state(seed) {}
    uint64_t next() { return mix64(state += kGoldenGamma); }
    double uniform() { return unitFromHash(next()); }
    /// An integer in [0, n): the high half of (next()'s top 32 bits)·n (Lemire), without the
    /// 64-bit division of next() % n. Bias below n/2^32.
    uint32_t below(uint32_t n) { return uint32_t(((next() >> 32) * uint64_t(n)) >> 32); }
};

}  // namespace dirclust::detail
