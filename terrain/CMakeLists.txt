# The core library: no HTTP. One static library per module; `terrain` links them all.
# Module order follows the pipeline: mesh and geo first, tiles last.
set(TERRAIN_MODULES mesh geo io ingest triangulate pm error simplify tiles)
add_library(terrain INTERFACE)
foreach(mod IN LISTS TERRAIN_MODULES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${mod}/CMakeLists.txt)
    add_subdirectory(${mod})
    target_link_libraries(terrain INTERFACE terrain_${mod})
  endif()
endforeach()
