terrain_test(test_pyramid SOURCES test_clip.cpp test_pyramid.cpp LIBS terrain)
