# Flash segmentation: signed distances of the scan to the reference surface, flash candidates, outlier
# removal, regions, height statistics and the height-map image. OpenCV stays inside height_map.cpp.
deflash_library(segmentation
  SOURCES src/point_cloud_surface.cpp src/cell_grid.cpp src/segmentation.cpp src/height_map.cpp
  PUBLIC_DEPENDS deflash::geometry
  PRIVATE_DEPENDS deflash::io ${OpenCV_LIBS} OpenMP::OpenMP_CXX)
