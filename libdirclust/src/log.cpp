#include "dirclust/log.h"

#include <mutex>

namespace dirclust {

namespace {
std::mutex& sinkMutex() {
    static std::mutex m;
    return m;
}
LogSink& sinkRef() {
    static LogSink s;
    return s;
}
}  // namespace

void setLogSink(LogSink sink) {
    std::lock_guard<std::mutex> lock(sinkMutex());
    sinkRef() = std::move(sink);
}

void log(LogLevel level, const std::string& message) {
    std::lock_guard<std::mutex> lock(sinkMutex());
    if (sinkRef()) sinkRef()(level, message);
}

}  // namespace dirclust
