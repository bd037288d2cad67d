# Terrain source readers (LAS, XYZ text, PCD/PLY via PCL, rasters via GDAL). Globbed so a new
# reader is one new .cpp file.
file(GLOB TERRAIN_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(terrain_io STATIC ${TERRAIN_IO_SOURCES})
target_include_directories(terrain_io PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(terrain_io PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(terrain_io PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(terrain_io PUBLIC terrain_mesh PRIVATE GDAL::GDAL ${PCL_LIBRARIES})
