// Placeholder until the USD reader/writer lands (owned by the USD work).
#include "dirclust/error.h"
#include "dirclust/io/usd.h"

namespace dirclust::io {
Scene loadUsdScene(const std::filesystem::path& path) {
    throw Error(path.string() + ": USD input is not available in this build yet");
}
void appendUsdStage(Scene&, const std::filesystem::path& path, const std::string&, const double*) {
    throw Error(path.string() + ": USD input is not available in this build yet");
}
std::string writeUsda(const Scene&) { throw Error("USD output is not available in this build yet"); }
}  // namespace dirclust::io
