# Path fitting: body contour, lifting onto the flash root, fitting/verification split, cubic B-spline
# interpolation and least-squares approximation, B-spline surface fits, IGES export, validation, path image.
# OpenCV stays inside the .cpp files.
deflash_library(pathfit
  SOURCES src/contour.cpp src/lift.cpp src/basis.cpp src/nurbs.cpp src/validation.cpp src/evidence.cpp src/path_image.cpp
          src/approximation.cpp src/bspline_surface.cpp src/iges.cpp src/path_track.cpp
  PUBLIC_DEPENDS deflash::core deflash::geometry Eigen3::Eigen
  PRIVATE_DEPENDS deflash::io opencv_core opencv_imgproc opencv_imgcodecs)
