// Random numbers for Monte Carlo checks in tests: a seeded uniform stream and uniform
// directions.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "dirclust/vec.h"

namespace dirclust::test {

/// Uniform numbers in [0, 1) from the raw mt19937_64 sequence, which the standard fixes
/// (its distributions are not fixed), so a test's samples are the same everywhere.
struct Uniform {
    explicit Uniform(uint64_t seed) : engine(seed) {}
    double operator()() { return double(engine() >> 11) * 0x1.0p-53; }
    std::mt19937_64 engine;
};

/// A direction uniform over the unit sphere (two numbers from `u`).
inline Vec3 uniformSphere(Uniform& u) {
    const double z = 1 - 2 * u();
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    const double phi = 2 * kPi * u();
    return {r * std::cos(phi), r * std::sin(phi), z};
}

}  // namespace dirclust::test
