terrain_test(test_cli_ingest SOURCES test_cli_ingest.cpp LIBS terrain_mesh nlohmann_json::nlohmann_json)
add_dependencies(test_cli_ingest terrain-lod)
