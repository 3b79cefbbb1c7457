# Laser-profile scans: organized height grids from profile scanners (descriptor + PCD / CSV / 16-bit
# PNG / TIFF) and the grid-aware Gaussian filter that smooths them without smearing across gaps and edges.
deflash_library(profile
  SOURCES src/profile_scan.cpp src/height_grid.cpp src/grid_filter.cpp
  PUBLIC_DEPENDS deflash::core
  PRIVATE_DEPENDS deflash::io deflash::geometry yaml-cpp opencv_core opencv_imgcodecs OpenMP::OpenMP_CXX)
