// The solver's random streams.
#pragma once

#include "dirclust/hash.h"

namespace dirclust::detail {

/// SplitMix64 (dirclust/hash.h): a counter-based generator, so each link's (and each probe
/// set's) random numbers depend only on its identity and the seed, not on thread scheduling.
using Rng = SplitMix64;

}  // namespace dirclust::detail
