terrain_test(test_tiles SOURCES test_tms.cpp test_quantized_mesh.cpp test_real_tiles.cpp test_layer_json.cpp
  LIBS terrain_tiles)
# The CLI test runs the built binary; it is its own target so the codec tests do not wait for the
# whole service to build.
terrain_test(test_tile_info_cli SOURCES test_tile_info_cli.cpp LIBS terrain_tiles)
add_dependencies(test_tile_info_cli terrain-lod)

