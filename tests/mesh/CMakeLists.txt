terrain_test(test_mesh SOURCES test_mesh.cpp test_mesh_io.cpp LIBS terrain_mesh)
