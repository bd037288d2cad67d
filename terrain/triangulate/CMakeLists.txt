# Delaunay TIN (CGAL). CGAL translation units: delaunay.cpp (about 15 s and 1 GB to compile), grid.cpp
# (predicates only) and constrained.cpp (the tiles' fill).
add_library(terrain_triangulate STATIC delaunay.cpp grid.cpp constrained.cpp)
target_include_directories(terrain_triangulate PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_triangulate PUBLIC terrain_mesh PRIVATE CGAL::CGAL)
