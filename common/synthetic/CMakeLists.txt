# Synthetic test data: laser-profile raster scans (core only) and whole castings with exact ground truth.
# The castings need deflash::geometry (and deflash::io to write and read them); a build restricted with
# DEFLASH_ONLY to components without them still gets the raster scans.
set(_synthetic_sources src/raster_scan.cpp)
set(_synthetic_public deflash::core)
set(_synthetic_private)
set(_synthetic_with_geometry OFF)
if(NOT DEFLASH_ONLY OR "geometry" IN_LIST DEFLASH_ONLY)
  set(_synthetic_with_geometry ON)
  list(APPEND _synthetic_sources src/casting.cpp src/casting_model.cpp src/casting_shape.cpp src/casting_mesh.cpp)
  list(APPEND _synthetic_public deflash::geometry Eigen3::Eigen)
  if(NOT DEFLASH_ONLY OR "io" IN_LIST DEFLASH_ONLY)
    list(APPEND _synthetic_sources src/casting_io.cpp)
    list(APPEND _synthetic_private deflash::io nlohmann_json::nlohmann_json)
  endif()
endif()
deflash_library(synthetic SOURCES ${_synthetic_sources} PUBLIC_DEPENDS ${_synthetic_public}
  PRIVATE_DEPENDS ${_synthetic_private})
