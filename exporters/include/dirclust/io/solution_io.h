// Saving and loading a Solution (DIR/solution.bin), so that `dirclust render DIR` and the
// exporters can work from a solve's output directory.
//
// Format (all numbers little-endian, whatever the host): 8-byte magic "DCSOLN\r\n", u32
// version (1), u32 reserved (0), then sections, each a u64 count followed by its records:
//   elements:          u32 object, u32 face, u8 count, 4×3 f64 corners, 4×2 f64 param,
//                      3 f64 normal, f64 area, 3 f64 radiosity, 3 f64 irradiance, i32 glossy
//   faceElementBegin:  per object: u64 n, n × u32
//   polygonRadiosity:  per object: u64 n, n × 3 f64
//   polygonArea:       per object: u64 n, n × f64
//   glossy:            i32 order, u64 n (= (order+1)²), n × 3 f64
//   incidentSh1:       12 f64 per element entry
// and an 8-byte end marker "DCSOLEND". Loading checks every count against the bytes left.
#pragma once

#include <filesystem>
#include <string>

#include "dirclust/scene.h"
#include "dirclust/solution.h"

namespace dirclust::io {

constexpr uint32_t kSolutionFormatVersion = 1;

std::string serializeSolution(const Solution& solution);
/// Throws dirclust::Error naming `where` and what is wrong (bad magic, unsupported version,
/// truncated section, count too large for the file, out-of-range values).
Solution deserializeSolution(const std::string& bytes, const std::string& where);

/// Writes through a temporary name and a rename; throws dirclust::Error on I/O failure.
void saveSolution(const Solution& solution, const std::filesystem::path& file);
Solution loadSolution(const std::filesystem::path& file);

/// Throws dirclust::Error when the solution does not fit the scene (object or face indices
/// out of range, per-polygon tables of the wrong size): a solution.bin from another scene.
void checkSolutionMatchesScene(const Scene& scene, const Solution& solution,
                               const std::string& where);

}  // namespace dirclust::io
