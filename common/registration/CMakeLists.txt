# Registration of the reference model onto a scan: voxel grids, FPFH features, RANSAC over feature
# correspondences (coarse), multi-level robust ICP (fine), quality gate. Own FPFH over geometry::KdTree,
# so no PCL (and no VTK) is linked.
deflash_library(registration
  SOURCES src/options.cpp src/sampling.cpp src/features.cpp src/ransac.cpp src/icp.cpp src/registration.cpp
  PUBLIC_DEPENDS deflash::geometry Eigen3::Eigen
  PRIVATE_DEPENDS OpenMP::OpenMP_CXX)
