# Simplifiers on the progressive mesh: the greedy baselines (QEM, shortest edge) and any other
# method added as its own .cpp here; greedy_insertion.cpp (the grid-refining baseline the tiles are
# compared against) is the one CGAL unit.
file(GLOB TERRAIN_SIMPLIFY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(terrain_simplify STATIC ${TERRAIN_SIMPLIFY_SOURCES})
target_include_directories(terrain_simplify PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_simplify PUBLIC terrain_pm terrain_error terrain_mesh PRIVATE CGAL::CGAL)
