# Ingest pipeline: read (terrain_io) -> units, CRS, dedup -> WGS 84 + geoid -> ENU -> PCL filters.
add_library(terrain_ingest STATIC ingest.cpp filters.cpp)
target_include_directories(terrain_ingest PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_ingest PUBLIC terrain_io terrain_geo terrain_mesh)
# PCL only for filters.cpp (StatisticalOutlierRemoval, VoxelGrid).
target_include_directories(terrain_ingest PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(terrain_ingest PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(terrain_ingest PRIVATE ${PCL_LIBRARIES})
