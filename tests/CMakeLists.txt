# Unit and property tests, one folder per module of terrain/ (plus cli/ and integration/).
# Tests read real files from tests/data and samples/ only, so they pass from a clone alone.
include(GoogleTest)

# terrain_test(NAME SOURCES a.cpp b.cpp LIBS lib...): one GoogleTest binary, every TEST a ctest entry.
function(terrain_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    TERRAIN_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
    TERRAIN_SAMPLES="${PROJECT_SOURCE_DIR}/samples"
    TERRAIN_CLI="$<TARGET_FILE:terrain-lod>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

file(GLOB TEST_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir IN LISTS TEST_DIRS)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
