// Shared helpers for the terrain/io tests: scratch files and error-message assertions.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "terrain/io/point_source.h"

namespace io_test {

// A fresh path in the test temp dir, unique per test so ctest can run tests in parallel.
inline std::string temp_path(const std::string& name) {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    std::filesystem::path dir = std::filesystem::path(testing::TempDir()) / "terrain_io" /
                                (std::string(info->test_suite_name()) + "." + info->name());
    std::filesystem::create_directories(dir);
    std::filesystem::remove(dir / name);  // left over from an earlier run
    return (dir / name).string();
}

inline std::string write_text(const std::string& name, const std::string& text) {
    std::string path = temp_path(name);
    std::ofstream(path, std::ios::binary) << text;
    return path;
}

// Runs read_points and returns the ReadError message ("" when no error was thrown).
inline std::string read_error(const std::string& path, const std::string& format = "") {
    try {
        terrain::read_points(path, format);
    } catch (const terrain::ReadError& e) {
        return e.what();
    }
    return "";
}

// Exact comparison: every format under test stores these values without rounding.
inline void expect_xyz(const terrain::SourcePoints& sp, const std::vector<terrain::Vec3>& want) {
    ASSERT_EQ(sp.points.size(), want.size());
    for (size_t i = 0; i < want.size(); ++i) {
        EXPECT_EQ(sp.points[i].x, want[i].x) << i;
        EXPECT_EQ(sp.points[i].y, want[i].y) << i;
        EXPECT_EQ(sp.points[i].z, want[i].z) << i;
    }
}

}  // namespace io_test

#define EXPECT_READ_ERROR(path, substring)                                         \
    do {                                                                           \
        const std::string msg_ = io_test::read_error(path);                        \
        EXPECT_NE(msg_.find(substring), std::string::npos) << "message: " << msg_; \
    } while (0)
