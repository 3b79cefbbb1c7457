deflash_test(test_core SOURCES point_cloud_test.cpp raster_scan_test.cpp helpers_test.cpp DEPENDS deflash::core deflash::synthetic)
