deflash_test(test_io
  SOURCES ply_test.cpp pcd_test.cpp point_cloud_io_test.cpp file_format_test.cpp data_roots_test.cpp
  DEPENDS deflash::io deflash::synthetic deflash::test_support)
