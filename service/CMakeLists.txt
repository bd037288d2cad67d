# The service layer: the terrain-lod binary (CLI subcommands and `serve`), config, storage, jobs.
# terrain_service_core is the service without the terrain modules (the service tests plug in
# their own pipelines); terrain_service_pipeline adds the production pipeline; terrain_service
# adds the subcommand table.
pkg_check_modules(PROJ REQUIRED IMPORTED_TARGET proj)
add_library(terrain_service_core STATIC args.cpp config.cpp storage.cpp jobs.cpp pipeline.cpp service.cpp http_server.cpp)
target_include_directories(terrain_service_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_service_core PUBLIC terrain_api nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
                      Threads::Threads PRIVATE PkgConfig::PROJ)
# The browser viewer's default folder for a binary run from the build tree (config.cpp).
set_property(SOURCE config.cpp APPEND PROPERTY COMPILE_DEFINITIONS TERRAIN_LOD_VIEWER_SOURCE="${PROJECT_SOURCE_DIR}/viewer")

add_library(terrain_service_pipeline STATIC default_pipeline.cpp terrain_pipeline.cpp)
target_link_libraries(terrain_service_pipeline PUBLIC terrain_service_core terrain)

file(GLOB TERRAIN_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_library(terrain_service STATIC ${TERRAIN_COMMAND_SOURCES})
target_include_directories(terrain_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_service PUBLIC terrain_service_pipeline terrain_service_core terrain_api terrain nlohmann_json::nlohmann_json Threads::Threads)

add_executable(terrain-lod main.cpp)
target_link_libraries(terrain-lod PRIVATE terrain_service)
install(TARGETS terrain-lod RUNTIME DESTINATION bin)
# The viewer beside it (share/terrain-lod/viewer, found from bin/ by config.cpp), with CesiumJS's
# prebuilt Build/Cesium when scripts/viewer-deps.sh has installed it.
install(FILES ${PROJECT_SOURCE_DIR}/viewer/index.html ${PROJECT_SOURCE_DIR}/viewer/viewer.js ${PROJECT_SOURCE_DIR}/viewer/viewer.css
        DESTINATION share/terrain-lod/viewer)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/viewer/node_modules/cesium/Build/Cesium/
        DESTINATION share/terrain-lod/viewer/node_modules/cesium/Build/Cesium OPTIONAL)
