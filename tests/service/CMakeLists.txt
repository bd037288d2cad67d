terrain_test(test_service SOURCES test_config.cpp test_storage.cpp test_jobs.cpp test_service.cpp test_limits.cpp LIBS terrain_service_core)
