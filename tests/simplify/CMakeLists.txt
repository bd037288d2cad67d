terrain_test(test_simplify SOURCES test_simplify.cpp LIBS terrain_simplify terrain_error)
terrain_test(test_cli_simplify SOURCES test_cli_simplify.cpp LIBS terrain_error nlohmann_json::nlohmann_json)
add_dependencies(test_cli_simplify terrain-lod)
