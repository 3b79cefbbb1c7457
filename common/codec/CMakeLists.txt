find_package(ZLIB REQUIRED)

deflash_library(codec
  SOURCES src/draco_codec.cpp src/quantization.cpp src/payload_layout.cpp src/grid_runs.cpp
  PUBLIC_DEPENDS deflash::core
  PRIVATE_DEPENDS draco::draco ZLIB::ZLIB)
