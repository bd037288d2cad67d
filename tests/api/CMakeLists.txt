terrain_test(test_api SOURCES test_validate.cpp test_upload_probe.cpp test_routes.cpp LIBS terrain_api)
