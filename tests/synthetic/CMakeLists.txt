deflash_test(test_synthetic SOURCES casting_test.cpp casting_io_test.cpp weld_scan_test.cpp
  DEPENDS deflash::synthetic deflash::geometry deflash::io deflash::test_support OpenMP::OpenMP_CXX)
