// Fuzz harnesses of every parser the service owns. Each harness takes raw bytes and returns 1 when
// the parser accepted them, 0 when it rejected them with our own error type (ReadError,
// MeshFormatError, ApiError, std::runtime_error from the codecs). Anything else escapes: another
// exception type, or Violation when an accepted result breaks an invariant the parser promises.
// libFuzzer (fuzz_main.cpp, -DTERRAIN_FUZZ=ON with clang) turns an escape into a crash report;
// test_fuzz_replay.cpp feeds the committed corpus and regression inputs through the same functions
// in the ordinary Release and ASan builds.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace terrain::fuzz {

struct Violation : std::logic_error {
    using std::logic_error::logic_error;
};

int las(const uint8_t* data, size_t size);      // terrain/io LAS reader + the upload probe (format=las)
int xyz(const uint8_t* data, size_t size);      // terrain/io XYZ/CSV reader + the upload probe (format=xyz)
int mesh(const uint8_t* data, size_t size);     // terrain/mesh OFF/PLY/OBJ readers, chosen by the first bytes
int qmesh(const uint8_t* data, size_t size);    // terrain/tiles quantized-mesh decoder
int pm(const uint8_t* data, size_t size);       // terrain/pm progressive-mesh file loader ("TLPM")
int request(const uint8_t* data, size_t size);  // api/validate: bbox, tile path, queries, JSON bodies, Accept

struct Target {
    const char* name;
    int (*run)(const uint8_t*, size_t);
};
inline constexpr Target kTargets[] = {{"las", las},   {"xyz", xyz}, {"mesh", mesh},
                                      {"qmesh", qmesh}, {"pm", pm},   {"request", request}};

// The path of an in-memory file (memfd) holding exactly these bytes, for parsers that take a path.
// One file per process, rewritten on every call, so a fuzz run does no disk I/O.
std::string as_file(const uint8_t* data, size_t size);

}  // namespace terrain::fuzz
