// Replays every committed fuzz input (tests/fuzz/corpus/<target>/ and tests/fuzz/regressions/<target>/)
// through the same harnesses libFuzzer runs, so inputs that once crashed a parser are checked by every
// ordinary build (Release and ASan), not only by the clang fuzz build.
// Each input must be parsed or rejected with our error type; seeds named valid-* are real files
// (or prefixes that stay well-formed) and must be accepted.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string_view>
#include <vector>

#include "tests/fuzz/fuzz_targets.h"

namespace fs = std::filesystem;
using namespace terrain::fuzz;

namespace {

const fs::path kFuzzDir = fs::path(TERRAIN_TEST_DATA).parent_path() / "fuzz";

std::vector<fs::path> inputs(const std::string& kind, const std::string& target) {
    std::vector<fs::path> files;
    const fs::path dir = kFuzzDir / kind / target;
    if (fs::is_directory(dir))
        for (const auto& e : fs::directory_iterator(dir))
            if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    return files;
}

void replay(const std::string& target) {
    const Target* t = nullptr;
    for (const Target& c : kTargets)
        if (c.name == target) t = &c;
    ASSERT_NE(t, nullptr);
    const auto corpus = inputs("corpus", target);
    ASSERT_FALSE(corpus.empty()) << "no seed corpus in " << (kFuzzDir / "corpus" / target);
    auto files = corpus;
    const auto regressions = inputs("regressions", target);
    files.insert(files.end(), regressions.begin(), regressions.end());
    size_t accepted = 0, valid_seeds = 0;
    for (const fs::path& f : files) {
        std::ifstream in(f, std::ios::binary);
        const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        int r = -1;
        try {
            r = t->run(bytes.data(), bytes.size());
        } catch (const Violation& e) {
            ADD_FAILURE() << f << ": invariant broken: " << e.what();
            continue;
        } catch (const std::exception& e) {
            ADD_FAILURE() << f << ": escaped with a foreign exception: " << e.what();
            continue;
        }
        accepted += r == 1;
        if (std::string_view(f.filename().string()).starts_with("valid-")) {
            ++valid_seeds;
            EXPECT_EQ(r, 1) << f << " is a well-formed file but was rejected";
        }
    }
    EXPECT_GT(valid_seeds, 0u) << "target " << target << " has no valid-* seed";
    testing::Test::RecordProperty("inputs", int(files.size()));
    testing::Test::RecordProperty("accepted", int(accepted));
}

}  // namespace

TEST(FuzzReplay, Las) { replay("las"); }
TEST(FuzzReplay, Xyz) { replay("xyz"); }
TEST(FuzzReplay, Mesh) { replay("mesh"); }
TEST(FuzzReplay, QuantizedMesh) { replay("qmesh"); }
TEST(FuzzReplay, ProgressiveMesh) { replay("pm"); }
TEST(FuzzReplay, Request) { replay("request"); }
