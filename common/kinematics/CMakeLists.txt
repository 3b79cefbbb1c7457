# Robot arms from published kinematics: forward and analytic inverse kinematics (Universal Robots DH,
# spherical-wrist "OPW" arms), joint limits, singularity margins, the reach check of a job's moves and a
# coarse collision check of arm and tool against part and fixture (FCL stays inside collision.cpp).
find_package(fcl 0.7 REQUIRED GLOBAL)
deflash_library(kinematics
  SOURCES src/models.cpp src/ur.cpp src/opw.cpp src/reach.cpp src/collision.cpp
  PUBLIC_DEPENDS deflash::core Eigen3::Eigen
  PRIVATE_DEPENDS fcl)
