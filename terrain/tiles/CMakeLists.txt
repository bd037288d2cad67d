# Cesium quantized-mesh-1.0 tiles: geographic TMS math, tile codec, gzip, layer.json.
add_library(terrain_tiles STATIC tms.cpp quantized_mesh.cpp gzip.cpp layer_json.cpp clip.cpp fill.cpp level_cut.cpp pyramid.cpp terrain_model.cpp)
target_include_directories(terrain_tiles PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_tiles PUBLIC terrain_mesh terrain_pm terrain_geo terrain_ingest terrain_triangulate terrain_simplify nlohmann_json::nlohmann_json PRIVATE ZLIB::ZLIB)
