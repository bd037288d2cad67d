# Coordinate frames: CRS parsing and transforms (GDAL/PROJ), geoid heights, local ENU (GeographicLib).
add_library(terrain_geo STATIC crs.cpp geoid.cpp local_frame.cpp geo_plane.cpp)
target_include_directories(terrain_geo PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(terrain_geo PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(terrain_geo PUBLIC terrain_mesh PRIVATE GDAL::GDAL ${GeographicLib_LIBRARIES})
