// The solver's random streams.
#pragma once

#include <cstdint>

namespace dirclust::detail {

/// SplitMix64: a counter-based generator, so each link's (and each probe set's) random
/// numbers depend only on its identity and the seed, not on thread scheduling.
struct Rng {
    uint64_t state;
    explicit Rng(uint64_t seed) : state(seed) {}
    uint64_t next() {
        uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
    /// An integer in [0, n): the high half of (next()'s top 32 bits)·n (Lemire), without the
    /// 64-bit division of next() % n, which the per-link shuffles spent ~40 cycles a draw
    /// on. Bias below n/2^32 (1e-6 for the shuffles' n <= 4096).
    uint32_t below(uint32_t n) { return uint32_t(((next() >> 32) * uint64_t(n)) >> 32); }
};

}  // namespace dirclust::detail
