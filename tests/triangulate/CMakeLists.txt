terrain_test(test_triangulate SOURCES test_triangulate.cpp test_triangulate_data.cpp test_triangulate_grid.cpp
             LIBS terrain_triangulate terrain_ingest)
