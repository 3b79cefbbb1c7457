deflash_library(synthetic SOURCES src/raster_scan.cpp PUBLIC_DEPENDS deflash::core)
