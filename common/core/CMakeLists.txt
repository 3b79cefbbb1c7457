deflash_library(core SOURCES src/point_cloud.cpp)
