// Counter-based random numbers: SplitMix64 (Steele, Lea and Flood 2014) as a hash, so that
// every sample point's numbers depend only on its key, never on threads or order.
#pragma once

#include <cstdint>

namespace dirclust::detail {

/// SplitMix64's output for state x: the golden-ratio increment, then the finaliser (a
/// bijection of 64-bit words).
inline uint64_t splitmix64(uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

/// A key for (a, b) under `seed`; distinct inputs give independent-looking keys.
inline uint64_t hashKey(uint64_t seed, uint64_t a, uint64_t b = 0) {
    return splitmix64(splitmix64(splitmix64(seed) ^ a) ^ (b * 0xD6E8FEB86659FD93ull));
}

/// Uniform double in [0,1) from the top 53 bits of a hash.
inline double unitFromHash(uint64_t h) { return double(h >> 11) * (1.0 / 9007199254740992.0); }

}  // namespace dirclust::detail
