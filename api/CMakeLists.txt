# HTTP routes, request validation and JSON/problem+json contracts of the REST API (api/openapi.yaml).
# No storage and no pipeline here: the routes talk to the service through api/backend.h.
add_library(terrain_api STATIC problem.cpp validate.cpp upload_probe.cpp metrics.cpp routes.cpp static_files.cpp)
target_include_directories(terrain_api PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_api PUBLIC nlohmann_json::nlohmann_json PkgConfig::HTTPLIB ZLIB::ZLIB Threads::Threads)
