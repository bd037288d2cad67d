terrain_test(test_service SOURCES test_config.cpp test_storage.cpp test_jobs.cpp test_service.cpp LIBS terrain_service_core)
