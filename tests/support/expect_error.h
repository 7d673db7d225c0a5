// Checking that code refuses with a dirclust::Error whose message says what it should.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "dirclust/error.h"

namespace dirclust::test {

/// Runs `f`, which must throw dirclust::Error with `substring` in its message (a test
/// failure otherwise, naming the message).
inline void expectError(const std::function<void()>& f, const std::string& substring) {
    try {
        f();
        ADD_FAILURE() << "expected dirclust::Error containing: " << substring;
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(substring), std::string::npos)
            << "message: " << e.what() << "\nexpected to contain: " << substring;
    }
}

}  // namespace dirclust::test
