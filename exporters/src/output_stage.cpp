#include "dirclust/io/output_stage.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <fstream>
#include <mutex>
#include <random>
#include <set>
#include <vector>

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
    // Remember the topmost directory we create, so a failed run can remove it again.
    for (fs::path p = fs::absolute(m_dir, ec); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
        m_created = p;
        if (p == p.parent_path()) break;
    }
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
    // A run that did not commit leaves no directory it created (if nothing else is there).
    if (!m_committed && !m_created.empty()) {
        bool empty = true;
        for (auto it = fs::recursive_directory_iterator(m_created, ec); !ec && it != fs::recursive_directory_iterator();
             it.increment(ec))
            if (!it->is_directory()) {
                empty = false;
                break;
            }
        if (empty && !ec) fs::remove_all(m_created, ec);
    }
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
    std::vector<fs::path> staged;
    for (auto it = fs::recursive_directory_iterator(m_stage, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec))
        if (it->is_regular_file()) staged.push_back(fs::relative(it->path(), m_stage));
    if (ec) throw Error(m_stage.string() + ": cannot list staged outputs: " + ec.message());
    std::sort(staged.begin(), staged.end());
    for (const fs::path& rel : staged)
        if (fs::is_directory(m_dir / rel, ec))
            throw Error((m_dir / rel).string() + ": is a directory; cannot replace it with an output file");
    // Set existing files aside, move the new ones in; undo everything on a failure.
    const std::string aside = ".dirclust-old-" + uniqueSuffix();
    std::vector<std::pair<fs::path, fs::path>> setAside;  // (target, backup)
    std::vector<fs::path> moved;
    auto rollback = [&] {
        std::error_code e2;
        for (const fs::path& t : moved) fs::remove(t, e2);
        for (const auto& [target, backup] : setAside) fs::rename(backup, target, e2);
    };
    // Earlier outputs of replaced folders that this run does not write again go aside too.
    std::vector<fs::path> stale;
    for (const auto& [folder, extensions] : m_replaced) {
        std::error_code e2;
        if (!fs::is_directory(m_dir / folder, e2)) continue;
        for (auto it = fs::directory_iterator(m_dir / folder, e2); !e2 && it != fs::directory_iterator(); it.increment(e2)) {
            if (!it->is_regular_file()) continue;
            const fs::path rel = fs::relative(it->path(), m_dir);
            const std::string ext = it->path().extension().string();
            if (std::find(extensions.begin(), extensions.end(), ext) == extensions.end()) continue;
            if (!std::binary_search(staged.begin(), staged.end(), rel)) stale.push_back(m_dir / rel);
        }
    }
    for (const fs::path& target : stale) {
        const fs::path backup = target.string() + aside;
        fs::rename(target, backup, ec);
        if (ec) {
            rollback();
            throw Error(target.string() + ": cannot remove the earlier output: " + ec.message());
        }
        setAside.emplace_back(target, backup);
    }
    for (const fs::path& rel : staged) {
        const fs::path target = m_dir / rel;
        fs::create_directories(target.parent_path(), ec);
        if (fs::exists(target, ec)) {
            const fs::path backup = target.string() + aside;
            fs::rename(target, backup, ec);
            if (ec) {
                rollback();
                throw Error(target.string() + ": cannot replace: " + ec.message());
            }
            setAside.emplace_back(target, backup);
        }
        fs::rename(m_stage / rel, target, ec);
        if (ec) {
            rollback();
            throw Error(target.string() + ": cannot move output into place: " + ec.message());
        }
        moved.push_back(target);
    }
    for (const auto& entry : setAside) fs::remove(entry.second, ec);
    m_committed = true;
}

void OutputStage::replaceFolder(const std::string& relative, const std::vector<std::string>& extensions) const {
    m_replaced.emplace_back(relative, extensions);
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
