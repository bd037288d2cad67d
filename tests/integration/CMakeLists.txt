# Black-box tests of `terrain-lod serve`: the real binary on a free port with a temp data dir,
# driven with curl. One ctest entry for the whole binary (not one per case as terrain_test
# registers them): each process start costs a server start, and the bad-input table shares one
# server. `test_integration --gtest_list_tests` shows every case; each reports on its own.
add_executable(test_integration test_serve.cpp)
target_link_libraries(test_integration PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
target_include_directories(test_integration PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(test_integration PRIVATE
  TERRAIN_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
  TERRAIN_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
  TERRAIN_CLI="$<TARGET_FILE:terrain-lod>")
add_dependencies(test_integration terrain-lod)
add_test(NAME integration.serve COMMAND test_integration --gtest_brief=1)
set_tests_properties(integration.serve PROPERTIES TIMEOUT 600)

# Crash consistency: SIGKILL at random points of upload-and-build cycles (test_crash.cpp).
add_executable(test_crash test_crash.cpp)
target_link_libraries(test_crash PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
target_include_directories(test_crash PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(test_crash PRIVATE
  TERRAIN_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
  TERRAIN_CLI="$<TARGET_FILE:terrain-lod>")
add_dependencies(test_crash terrain-lod)
add_test(NAME integration.crash COMMAND test_crash)
set_tests_properties(integration.crash PROPERTIES TIMEOUT 600)
if(TERRAIN_SANITIZE)
  # Builds run 3-5x slower under ASan: 8 cycles keep the test near a minute there.
  set_tests_properties(integration.crash PROPERTIES ENVIRONMENT TERRAIN_CRASH_CYCLES=8)
endif()
