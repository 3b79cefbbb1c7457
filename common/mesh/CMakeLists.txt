# Triangle-mesh references: checks and measures, even surface sampling (the reference cloud for
# registration), and exact closest-point / signed-distance queries (MeshSurface, a geometry::Surface).
deflash_library(mesh
  SOURCES src/mesh.cpp src/sampling.cpp src/mesh_surface.cpp
  PUBLIC_DEPENDS deflash::core deflash::geometry Eigen3::Eigen)
