# Error measurement: Metro-style Hausdorff (the only CGAL unit is hausdorff.cpp), exact vertical
# error of terrain TINs, and the incremental error field over a progressive mesh.
file(GLOB TERRAIN_ERROR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(terrain_error STATIC ${TERRAIN_ERROR_SOURCES})
target_include_directories(terrain_error PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_error PUBLIC terrain_mesh terrain_pm Threads::Threads PRIVATE CGAL::CGAL)
