# Point-cloud files: PLY and PCD readers and writers; triangle meshes: STL and PLY with faces.
# liblzf (Debian liblzf-dev) decodes and encodes PCD's binary_compressed data.
find_package(liblzf REQUIRED)
deflash_library(io
  SOURCES src/point_cloud_io.cpp src/ply.cpp src/pcd.cpp src/stl.cpp src/file_access.cpp src/text.cpp src/file.cpp src/file_format.cpp src/data_roots.cpp
  PUBLIC_DEPENDS deflash::core
  PRIVATE_DEPENDS liblzf::liblzf)
