terrain_test(test_error SOURCES test_hausdorff.cpp test_vertical_error.cpp test_local_error.cpp LIBS terrain_error terrain_pm)
