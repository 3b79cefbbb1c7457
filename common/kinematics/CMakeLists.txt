# Robot arms from published kinematics: forward and analytic inverse kinematics (Universal Robots DH,
# spherical-wrist "OPW" arms), joint limits, singularity margins and the reach check of a job's moves.
deflash_library(kinematics
  SOURCES src/models.cpp src/ur.cpp src/opw.cpp src/reach.cpp
  PUBLIC_DEPENDS deflash::core Eigen3::Eigen)
