terrain_test(test_tiles SOURCES test_tms.cpp test_quantized_mesh.cpp test_real_tiles.cpp test_layer_json.cpp
  LIBS terrain_tiles)
