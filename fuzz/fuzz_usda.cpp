// libFuzzer target: the strict .usda reader, io::loadUsdScene.
// See fuzz_inputs.h for how the bytes are used; a dirclust::Error is the expected answer to
// bad input, anything else is left to escape so that libFuzzer records the input.
#include <cstddef>
#include <cstdint>

#include "dirclust/error.h"
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        dirclust::fuzz::feedUsda(data, size);
    } catch (const dirclust::Error&) {
    }
    return 0;
}
