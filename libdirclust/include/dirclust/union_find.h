// Disjoint sets over 0..n-1 (union-find with path halving), for grouping corners and
// vertices that meet. One implementation for dirclust's libraries; not a stable API.
#pragma once

#include <cstdint>
#include <numeric>
#include <vector>

namespace dirclust::detail {

struct UnionFind {
    std::vector<uint32_t> parent;
    explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
    /// The representative of x's set.
    uint32_t find(uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    }
    /// Merges the sets of a and b (b's representative becomes the merged set's).
    void unite(uint32_t a, uint32_t b) { parent[find(a)] = find(b); }
};

}  // namespace dirclust::detail
