// Logging sink and progress reporting. The library never prints: hosts install a sink and
// a progress callback; the defaults discard everything.
#pragma once

#include <functional>
#include <string>

namespace dirclust {

enum class LogLevel { Debug, Info, Warning, Error };

/// Receives every message the library emits. Called from the thread that logs; the
/// library serialises calls, so the sink need not be thread-safe.
using LogSink = std::function<void(LogLevel, const std::string&)>;

/// Progress of a long operation: a stage name and its completed fraction in [0,1].
/// Returning false asks the operation to stop as soon as it can (it then throws Cancelled,
/// or for the solver, finishes with the solution it has).
using ProgressCallback = std::function<bool(const std::string& stage, double fraction)>;

void setLogSink(LogSink sink);
void log(LogLevel level, const std::string& message);

}  // namespace dirclust
