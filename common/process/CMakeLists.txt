# Grinding process plan: spans, passes, feeds and forces from the flash along the tool path, air moves,
# cycle time; the reach check of a cell's robot and the programs for three brands. No DDS, no point
# clouds: tool poses and a height profile in, moves, plan.json, programs and reach.png out. OpenCV stays
# inside cell_job.cpp.
deflash_library(process
  SOURCES src/plan.cpp src/programs.cpp src/cell_job.cpp
  PUBLIC_DEPENDS deflash::core deflash::robot deflash::kinematics Eigen3::Eigen
  PRIVATE_DEPENDS nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
