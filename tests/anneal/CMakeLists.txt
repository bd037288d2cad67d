terrain_test(test_anneal SOURCES test_anneal.cpp LIBS terrain_simplify terrain_error)
terrain_test(test_cli_anneal SOURCES test_cli_anneal.cpp LIBS terrain_error terrain_mesh nlohmann_json::nlohmann_json)
add_dependencies(test_cli_anneal terrain-lod)
