terrain_test(test_io
  SOURCES test_las.cpp test_xyz.cpp test_pcl.cpp test_raster.cpp test_detect.cpp
  LIBS terrain_io GDAL::GDAL)
