# Grinding process plan: spans, passes, feeds and forces from the flash along the tool path, air moves,
# cycle time. No DDS, no point clouds: tool poses and a height profile in, moves out.
deflash_library(process
  SOURCES src/plan.cpp src/programs.cpp
  PUBLIC_DEPENDS deflash::core deflash::robot Eigen3::Eigen)
