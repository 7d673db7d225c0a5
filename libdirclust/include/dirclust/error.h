// Errors and invariant checks.
//
// dirclust::Error is thrown for bad input or configuration; its message names the file,
// the key path or line, and the offending value (for example
// "scene.json: materials.white.reflectance[1] = 1.4 is above 1"). Hosts print it and exit
// with status 1. DC_CHECK guards programming invariants; a failure throws InternalError
// (exit status 2 in the CLI) with both sides printed.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace dirclust {

class Error : public std::runtime_error {
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

class InternalError : public std::logic_error {
public:
    explicit InternalError(const std::string& message) : std::logic_error(message) {}
};

/// Thrown when a progress callback asks to stop; the solver state stays valid.
class Cancelled : public std::runtime_error {
public:
    Cancelled() : std::runtime_error("cancelled") {}
};

namespace detail {
template <typename A, typename B>
[[noreturn]] void checkFailed(const char* file, int line, const char* expr, const A& a,
                              const B& b) {
    std::ostringstream s;
    s << file << ":" << line << ": check failed: " << expr << " (" << a << " vs " << b << ")";
    throw InternalError(s.str());
}
}  // namespace detail

}  // namespace dirclust

#define DC_CHECK_OP(a, op, b)                                                          \
    do {                                                                               \
        const auto& dcA_ = (a);                                                        \
        const auto& dcB_ = (b);                                                        \
        if (!(dcA_ op dcB_))                                                           \
            ::dirclust::detail::checkFailed(__FILE__, __LINE__, #a " " #op " " #b, dcA_, \
                                            dcB_);                                     \
    } while (0)
#define DC_CHECK(cond)                                                                    \
    do {                                                                                  \
        if (!(cond))                                                                      \
            throw ::dirclust::InternalError(std::string(__FILE__) + ":" +                 \
                                            std::to_string(__LINE__) + ": check failed: " \
                                            #cond);                                       \
    } while (0)
#define DC_CHECK_EQ(a, b) DC_CHECK_OP(a, ==, b)
#define DC_CHECK_LT(a, b) DC_CHECK_OP(a, <, b)
#define DC_CHECK_LE(a, b) DC_CHECK_OP(a, <=, b)
#define DC_CHECK_GE(a, b) DC_CHECK_OP(a, >=, b)
