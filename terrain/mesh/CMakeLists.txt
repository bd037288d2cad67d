add_library(terrain_mesh STATIC mesh.cpp mesh_io.cpp distance.cpp huge_pages.cpp)
target_include_directories(terrain_mesh PUBLIC ${PROJECT_SOURCE_DIR})
