terrain_test(test_pm SOURCES test_progressive_mesh.cpp LIBS terrain_pm ZLIB::ZLIB)
