# The browser viewer: static file serving (GoogleTest), the README's walkthrough against a real
# server, and the viewer in headless chromium against a real server (node + playwright-core from
# viewer/node_modules, installed by scripts/viewer-deps.sh). A missing node, chromium or
# node_modules fails the browser test with a message saying what to install: it is not skipped.
terrain_test(test_viewer_static SOURCES test_static_files.cpp test_viewer_config.cpp LIBS terrain_service_core terrain_api)

find_program(TERRAIN_NODE node)
if(NOT TERRAIN_NODE)
  set(TERRAIN_NODE node)  # fails at test time with "node: not found", which is the message needed
endif()
# Sanitizer builds serve about 3-5x slower: the test scales its timeouts.
set(viewer_slow 1)
if(TERRAIN_SANITIZE)
  set(viewer_slow 4)
endif()

add_test(NAME viewer.browser
         COMMAND ${TERRAIN_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.mjs
                 --server $<TARGET_FILE:terrain-lod> --viewer ${PROJECT_SOURCE_DIR}/viewer
                 --samples ${PROJECT_SOURCE_DIR}/samples --out ${CMAKE_CURRENT_BINARY_DIR}/artifacts --slow ${viewer_slow})
# Chromium with SwiftShader takes both cores while it draws: run it alone. The test stops itself
# (and its server) at 280 s x slow, under this limit.
math(EXPR viewer_timeout "300 * ${viewer_slow} + 60")
set_tests_properties(viewer.browser PROPERTIES TIMEOUT ${viewer_timeout} RUN_SERIAL TRUE)

add_test(NAME viewer.walkthrough
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/walkthrough_test.sh $<TARGET_FILE:terrain-lod> ${PROJECT_SOURCE_DIR}/samples)
set_tests_properties(viewer.walkthrough PROPERTIES TIMEOUT 600)
