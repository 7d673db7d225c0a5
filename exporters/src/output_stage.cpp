#include "dirclust/io/output_stage.h"

#include <unistd.h>

#include <atomic>
#include <cstring>
#include <fstream>
#include <mutex>
#include <random>
#include <set>

#include "dirclust/error.h"

namespace fs = std::filesystem;

namespace dirclust::io {

namespace {
std::mutex g_stagesMutex;
std::set<std::string>& activeStages() {
    static std::set<std::string> s;
    return s;
}
std::string uniqueSuffix() {
    static std::atomic<unsigned> counter{0};
    return std::to_string(::getpid()) + "-" + std::to_string(counter++);
}
}  // namespace

OutputStage::OutputStage(const fs::path& dir) : m_dir(dir) {
    std::error_code ec;
    if (fs::exists(m_dir, ec) && !fs::is_directory(m_dir, ec))
        throw Error(m_dir.string() + ": output path exists and is not a directory");
    fs::create_directories(m_dir, ec);
    if (ec) throw Error(m_dir.string() + ": cannot create output directory: " + ec.message());
    m_stage = m_dir / (".dirclust-tmp-" + uniqueSuffix());
    fs::create_directories(m_stage, ec);
    if (ec || ::access(m_stage.c_str(), W_OK) != 0)
        throw Error(m_dir.string() + ": output directory is not writable" +
                    (ec ? ": " + ec.message() : std::string()));
    std::lock_guard<std::mutex> lock(g_stagesMutex);
    activeStages().insert(m_stage.string());
}

OutputStage::~OutputStage() {
    std::error_code ec;
    fs::remove_all(m_stage, ec);
    std::lock_guard<std::mutex> lock(g_stagesMutex);
    activeStages().erase(m_stage.string());
}

fs::path OutputStage::path(const std::string& relative) const {
    fs::path p = m_stage / relative;
    std::error_code ec;
    fs::create_directories(p.parent_path(), ec);
    if (ec) throw Error(p.parent_path().string() + ": cannot create: " + ec.message());
    return p;
}

void OutputStage::writeText(const std::string& relative, const std::string& content) const {
    const fs::path p = path(relative);
    std::ofstream out(p, std::ios::binary);
    out << content;
    out.close();
    if (!out) throw Error(p.string() + ": write failed");
}

void OutputStage::commit() {
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(m_stage, ec);
         it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (ec) break;
        if (!it->is_regular_file()) continue;
        const fs::path rel = fs::relative(it->path(), m_stage);
        const fs::path target = m_dir / rel;
        fs::create_directories(target.parent_path(), ec);
        fs::rename(it->path(), target, ec);
        if (ec) throw Error(target.string() + ": cannot move output into place: " + ec.message());
    }
    m_committed = true;
}

void writeFileAtomic(const fs::path& file, const std::string& content) {
    const fs::path tmp = file.string() + ".tmp-" + uniqueSuffix();
    {
        std::ofstream out(tmp, std::ios::binary);
        if (!out) throw Error(file.string() + ": cannot write");
        out << content;
        out.close();
        if (!out) {
            std::error_code ec;
            fs::remove(tmp, ec);
            throw Error(file.string() + ": write failed");
        }
    }
    std::error_code ec;
    fs::rename(tmp, file, ec);
    if (ec) {
        fs::remove(tmp, ec);
        throw Error(file.string() + ": cannot rename into place");
    }
}

void removeActiveStages() noexcept {
    // Called from a signal handler: best effort, no locks.
    for (const std::string& s : activeStages()) {
        std::error_code ec;
        fs::remove_all(s, ec);
    }
}

}  // namespace dirclust::io
