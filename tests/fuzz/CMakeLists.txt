# Fuzz harnesses of every parser we own (fuzz_targets.h). Two uses of the same harness code:
#  - test_fuzz_replay: ordinary gtest binary replaying corpus/ and regressions/ (every build);
#  - fuzz_<target>: libFuzzer binaries, only with -DTERRAIN_FUZZ=ON and clang (scripts/fuzz.sh).
# The fuzz build compiles just the parser sources it needs (no CGAL, PCL, GDAL raster or httplib TUs),
# so a fresh fuzz build stays within a couple of minutes.
set(FUZZ_HARNESS fuzz_files.cpp fuzz_qmesh.cpp fuzz_request.cpp)

if(NOT TERRAIN_FUZZ)
  terrain_test(test_fuzz_replay SOURCES test_fuzz_replay.cpp ${FUZZ_HARNESS}
    LIBS terrain_io terrain_mesh terrain_pm terrain_tiles terrain_api ZLIB::ZLIB)
  # Writes corpus/pm/ (python3 make_seeds.py writes the other corpora).
  add_executable(make_pm_seeds EXCLUDE_FROM_ALL make_pm_seeds.cpp)
  target_link_libraries(make_pm_seeds PRIVATE terrain_pm)
  target_compile_definitions(make_pm_seeds PRIVATE TERRAIN_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")
  return()
endif()

set(SRC ${PROJECT_SOURCE_DIR})
add_library(fuzz_parsers STATIC
  ${SRC}/terrain/io/las_reader.cpp ${SRC}/terrain/io/xyz_reader.cpp ${SRC}/terrain/io/crs_info.cpp
  ${SRC}/terrain/tiles/quantized_mesh.cpp ${SRC}/terrain/tiles/gzip.cpp ${SRC}/terrain/tiles/tms.cpp
  ${SRC}/api/validate.cpp ${SRC}/api/problem.cpp ${SRC}/api/upload_probe.cpp
  ${FUZZ_HARNESS})
target_include_directories(fuzz_parsers PUBLIC ${SRC})
target_link_libraries(fuzz_parsers PUBLIC terrain_mesh terrain_pm nlohmann_json::nlohmann_json GDAL::GDAL ZLIB::ZLIB)

add_custom_target(fuzz_all)
foreach(target las xyz mesh qmesh pm request)
  add_executable(fuzz_${target} fuzz_main.cpp)
  target_compile_definitions(fuzz_${target} PRIVATE TERRAIN_FUZZ_TARGET=${target})
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${target} PRIVATE fuzz_parsers)
  add_dependencies(fuzz_all fuzz_${target})
endforeach()
