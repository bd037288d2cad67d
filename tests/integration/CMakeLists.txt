# Black-box tests of `terrain-lod serve`: the real binary on a free port with a temp data dir,
# driven with curl. They need the binary built first.
terrain_test(test_integration SOURCES test_serve.cpp LIBS nlohmann_json::nlohmann_json)
add_dependencies(test_integration terrain-lod)
