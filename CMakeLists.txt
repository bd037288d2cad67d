cmake_minimum_required(VERSION 3.25)
# C is enabled because PCL's VTK dependency looks up MPI for C.
project(terrain_lod VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(TERRAIN_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TERRAIN_TESTS "Build the tests" ON)
option(TERRAIN_BENCH "Build the benchmarks" ON)
# libFuzzer harnesses of the parsers (tests/fuzz, scripts/fuzz.sh). Needs clang; every TU gets
# coverage instrumentation plus ASan/UBSan, so use a build directory of its own.
option(TERRAIN_FUZZ "Build the libFuzzer targets (clang only)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

add_compile_options(-Wall -Wextra)
if(TERRAIN_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TERRAIN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TERRAIN_FUZZ needs clang: CC=clang CXX=clang++ cmake -DTERRAIN_FUZZ=ON ...")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(CGAL 5.5 REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common io filters kdtree search)
find_package(GDAL CONFIG REQUIRED)
find_package(GeographicLib REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# Every module of the core library is its own static library under terrain/<module>; terrain/
# links them into one INTERFACE target `terrain`. Dependencies point one way: service -> api -> terrain.
add_subdirectory(terrain)
add_subdirectory(api)
add_subdirectory(service)

if(TERRAIN_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(TERRAIN_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
