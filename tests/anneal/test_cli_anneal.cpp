// `terrain-lod simplify --method sa`, run as the built binary: the JSON's true Hausdorff figures
// agree with an independent measurement of the written mesh, a fixed seed reproduces the file, and
// bad sa options are usage errors.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <nlohmann/json.hpp>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "terrain/error/hausdorff.h"
#include "terrain/mesh/mesh_io.h"

using namespace terrain;

namespace {

struct CliRun {
    int code = -1;
    std::string out;
};

CliRun run(const std::string& args) {
    const std::string cmd = std::string(TERRAIN_CLI) + " " + args + " 2>/dev/null";
    CliRun r;
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
    const int status = pclose(p);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

const std::string kCow = TERRAIN_TEST_DATA "/cgal_cow.off";

TEST(CliAnneal, ReportsTrueHausdorffAndReproduces) {
    const std::string a = "/tmp/terrain-cli-anneal-a.ply", b = "/tmp/terrain-cli-anneal-b.ply";
    const std::string common = "simplify " + kCow + " --faces 116 --method sa --moves 400 --seed 9 --out ";
    const CliRun ra = run(common + a), rb = run(common + b);
    ASSERT_EQ(ra.code, 0) << ra.out;
    ASSERT_EQ(rb.code, 0) << rb.out;
    EXPECT_EQ(slurp(a), slurp(b));  // same seed, same bytes
    const auto j = nlohmann::json::parse(ra.out);
    EXPECT_EQ(j["output"]["faces"], 116);
    const auto& an = j["anneal"];
    EXPECT_EQ(an["moves"], 400);
    EXPECT_EQ(an["init"], "qem");
    EXPECT_LE(an["accepted"].get<int>(), 400);
    EXPECT_LE(an["final_hausdorff"].get<double>(), an["initial_hausdorff"].get<double>());
    // Work per move counts distance evaluations, not time: the same on both runs. Every move revives
    // at least one triangle, whose 12 backward samples (level 4 on a general mesh) are measured.
    EXPECT_EQ(an["distances_per_move"], nlohmann::json::parse(rb.out)["anneal"]["distances_per_move"]);
    EXPECT_GE(an["distances_per_move"].get<double>(), 12.0);
    // The reported final error is the measurer's on the written mesh (same sampling, same value).
    const Mesh cow = read_mesh(kCow), out = read_mesh(a);
    const double h = hausdorff(cow, out).hausdorff;
    EXPECT_NEAR(an["final_hausdorff"].get<double>(), h, 1e-4 * h);
    EXPECT_NEAR(j["hausdorff"].get<double>(), h, 1e-4 * h);
    // The initial error is QEM's, measured on a plain QEM run.
    const CliRun rq = run("simplify " + kCow + " --faces 116 --method qem --out /tmp/terrain-cli-anneal-q.ply");
    ASSERT_EQ(rq.code, 0);
    EXPECT_NEAR(an["initial_hausdorff"].get<double>(), nlohmann::json::parse(rq.out)["hausdorff"].get<double>(), 1e-9);
}

TEST(CliAnneal, BadOptionsAreUsageErrors) {
    const std::string base = "simplify " + kCow + " --faces 116 --method sa --out /tmp/terrain-cli-anneal-x.ply";
    EXPECT_EQ(run(base + " --moves 10 --time-limit 1").code, 2);
    EXPECT_EQ(run(base + " --init greedy").code, 2);
    EXPECT_EQ(run(base + " --proposal smart").code, 2);
    EXPECT_EQ(run(base + " --time-limit -3").code, 2);
    EXPECT_EQ(run(base + " --moves 0").code, 2);
    EXPECT_EQ(run(base + " --power 0.5").code, 2);
    EXPECT_EQ(run(base + " --acceptance 1").code, 2);
    EXPECT_EQ(run(base + " --backward-level 0").code, 2);
    EXPECT_EQ(run(base + " --forward-weight 0").code, 2);
    EXPECT_EQ(run(base + " --forward-weight -1").code, 2);
}

}  // namespace
