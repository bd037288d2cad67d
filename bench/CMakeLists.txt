# Benchmarks: Google Benchmark binaries and bench CLIs; never run by the tests.
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src IN LISTS BENCH_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE terrain benchmark::benchmark)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE TERRAIN_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
    TERRAIN_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
endforeach()
