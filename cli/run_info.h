// Small helpers shared by the subcommands: wall-clock timing and peak memory.
#pragma once

#include <chrono>
#include <cstdint>
#include <fstream>
#include <string>

namespace dirclust::cli {

inline double secondsSince(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Peak resident set size of this process (VmHWM), in bytes; 0 if unknown.
inline uint64_t peakRssBytes() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024ull;
    return 0;
}

/// Current resident set size of this process (VmRSS), in bytes; 0 if unknown.
inline uint64_t currentRssBytes() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6)) * 1024ull;
    return 0;
}

}  // namespace dirclust::cli
