# opencv: the tests write an 8-bit PNG, which the library itself never writes.
deflash_test(test_profile
  SOURCES profile_scan_test.cpp grid_filter_test.cpp
  DEPENDS deflash::profile deflash::io deflash::test_support opencv_core opencv_imgcodecs)
