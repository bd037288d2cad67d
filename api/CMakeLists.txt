# HTTP routes, request validation and JSON contracts (filled by the service work).
add_library(terrain_api INTERFACE)
target_link_libraries(terrain_api INTERFACE terrain)
