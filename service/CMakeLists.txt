# The service layer: the terrain-lod binary (CLI subcommands and `serve`), config, storage, jobs.
file(GLOB TERRAIN_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_library(terrain_service STATIC args.cpp ${TERRAIN_COMMAND_SOURCES})
target_include_directories(terrain_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(terrain_service PUBLIC terrain_api terrain nlohmann_json::nlohmann_json Threads::Threads)

add_executable(terrain-lod main.cpp)
target_link_libraries(terrain-lod PRIVATE terrain_service)
install(TARGETS terrain-lod RUNTIME DESTINATION bin)
