// libFuzzer entry point; TERRAIN_FUZZ_TARGET names the harness of fuzz_targets.h this binary runs.
// A Violation or a foreign exception is not caught here: std::terminate aborts and libFuzzer keeps
// the input as a crash.
#include "tests/fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    terrain::fuzz::TERRAIN_FUZZ_TARGET(data, size);
    return 0;
}
