# Benchmarks: Google Benchmark binaries and bench CLIs; never run by the tests.
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src IN LISTS BENCH_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  # bench CLIs have their own main(); the others share main.cpp
  if(name STREQUAL "bench_anneal" OR name STREQUAL "bench_levels_delatin")
    add_executable(${name} ${src})
  else()
    add_executable(${name} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  endif()
  target_link_libraries(${name} PRIVATE terrain benchmark::benchmark)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE TERRAIN_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
    TERRAIN_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
endforeach()
