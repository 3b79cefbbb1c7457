# Synthetic test data: laser-profile raster scans and whole castings with exact ground truth.
deflash_library(synthetic
  SOURCES src/raster_scan.cpp src/casting.cpp src/casting_model.cpp src/casting_shape.cpp src/casting_mesh.cpp
          src/casting_io.cpp src/weld_scan.cpp src/grinding.cpp
  PUBLIC_DEPENDS deflash::core deflash::geometry deflash::pathfit Eigen3::Eigen
  PRIVATE_DEPENDS deflash::io nlohmann_json::nlohmann_json)
