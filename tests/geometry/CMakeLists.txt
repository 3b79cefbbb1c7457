deflash_test(test_geometry SOURCES geometry_test.cpp DEPENDS deflash::geometry)
