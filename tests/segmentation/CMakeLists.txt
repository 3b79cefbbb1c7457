deflash_test(test_segmentation
  SOURCES point_cloud_surface_test.cpp segmentation_test.cpp height_map_test.cpp
  DEPENDS deflash::segmentation deflash::test_support OpenMP::OpenMP_CXX ${OpenCV_LIBS})

