terrain_test(test_anneal SOURCES test_anneal.cpp LIBS terrain_simplify terrain_error)
