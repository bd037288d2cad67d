add_library(terrain_pm STATIC progressive_mesh.cpp region_mesh.cpp)
target_include_directories(terrain_pm PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_pm PUBLIC terrain_mesh PRIVATE ZLIB::ZLIB)
