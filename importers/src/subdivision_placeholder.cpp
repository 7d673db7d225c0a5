// Placeholder until the OpenSubdiv refinement lands (owned by the subdivision work).
#include "dirclust/error.h"
#include "dirclust/io/subdivision.h"

namespace dirclust::io {
void refineSubdivision(Object&, const std::string& where) {
    throw Error(where + ": subdivision surfaces are not available in this build yet");
}
}  // namespace dirclust::io
