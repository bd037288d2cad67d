terrain_test(test_geo SOURCES test_crs.cpp test_geoid.cpp test_local_frame.cpp LIBS terrain_geo)
