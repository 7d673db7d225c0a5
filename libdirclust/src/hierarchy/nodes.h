// The nodes of the solver's hierarchy: surface elements (one tree per input face), clusters
// (one tree over all root elements) and the references links hold to them (an element, a
// cluster or a point light). Indices, not pointers.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "dirclust/vec.h"
#include "large_buffer.h"

namespace dirclust::detail {

/// The solver's large arrays (huge pages: large_buffer.h).
template <class T>
using LargeVector = std::vector<T, LargeBufferAllocator<T>>;

/// A node reference: 2 kind bits and a 30-bit index.
using NodeRef = uint32_t;
enum class NodeKind : uint32_t { Element = 0, Cluster = 1, Light = 2 };
constexpr uint32_t kNone = 0xFFFFFFFFu;
inline NodeRef makeRef(NodeKind kind, uint32_t index) { return (uint32_t(kind) << 30) | index; }
inline NodeKind refKind(NodeRef r) { return NodeKind(r >> 30); }
inline uint32_t refIndex(NodeRef r) { return r & 0x3FFFFFFFu; }

struct Element {
    // What the sweeps read and write for every element (the first 224 bytes: they are
    // memory-bound on this array), then what refinement, sampling and output use.
    Rgb radiosity;      ///< B
    double area = 0;
    Vec3 normal;
    int32_t glossy = -1;  ///< slot in the glossy arrays (Phong material), or -1 (diffuse)
    uint32_t parent = kNone, firstChild = kNone;
    uint8_t count = 3, childCount = 0, depth = 0;
    bool back = false;  ///< back side of a two-sided face
    float closure = 1;       ///< normalisation factor of the approximate (non-exact) surface part
    float closureExact = 1;  ///< and of the exact part (1 unless the approximate part is absent)
    uint32_t cluster = kNone;  ///< leaf cluster holding this element's root
    Rgb gatheredExact;   ///< irradiance gathered this sweep through exact element links
    Rgb gatheredSurface, gatheredLight;  ///< through the other links from surfaces / point lights
    Rgb irradiance;     ///< total irradiance after push (leaves)
    Rgb rho, emitted;   ///< reflectance, emitted radiosity Be = π Le
    std::array<Vec3, 4> corners{};
    std::array<Vec2, 4> param{};
    Vec3 center;
    double radius = 0;
    uint32_t object = 0, face = 0, material = 0;
    uint32_t level = 0, levelFace = 0;  ///< explicit hierarchy position (subdivision surfaces)
    bool closed = false;
    /// A coarse element of an explicit hierarchy (subdivision surface) stands for its finest
    /// descendants, fineBegin..fineEnd in Hierarchy::fineSurfaces[object]: area, normal and
    /// centre above are theirs (total, area-weighted), and its sample points lie on them.
    /// kNone for every other element (flat faces, finest levels).
    uint32_t fineBegin = kNone, fineEnd = kNone;
};

/// A sampled point on an element's surface: its normal there, and the finest face it lies
/// on (index into the object's FineSurface, kNone for a flat element).
struct SurfaceSample {
    Vec3 point, normal;
    uint32_t fine = kNone;
};

/// The finest faces of one explicit-hierarchy object in depth-first order of its element
/// tree, so that every face of every level covers one contiguous range of them.
struct FineSurface {
    std::vector<uint32_t> face;      ///< index into Object::levels.back().faces
    std::vector<double> areaPrefix;  ///< local-frame areas, size + 1
    /// Per level k (0 = Object::faces, k = Object::levels[k-1]): range of each face.
    std::vector<std::vector<uint32_t>> begin, end;
    double area(uint32_t i) const { return areaPrefix[i + 1] - areaPrefix[i]; }
};

/// Geometry of one finest face (local frame), computed when needed.
struct FineFace {
    std::array<Vec3, 4> corners{};
    Vec3 normal, center;
    uint8_t count = 3;
};

struct Cluster {
    Vec3 lo, hi, center;
    double radius = 0, volume = 0, area = 0;
    double rhoMax = 0;
    uint32_t parent = kNone;
    uint32_t firstChild = 0, childCount = 0;  ///< into Hierarchy::clusterChildren
    uint32_t rootBegin = 0, rootEnd = 0;      ///< range of Hierarchy::rootOrder
    uint8_t depth = 0;
};

}  // namespace dirclust::detail
