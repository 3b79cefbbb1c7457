# The casting generator; its file round trip only where deflash::io is part of the build.
set(_sources casting_test.cpp)
set(_depends deflash::synthetic deflash::geometry deflash::test_support OpenMP::OpenMP_CXX)
if(TARGET deflash::io)
  list(APPEND _sources casting_io_test.cpp)
  list(APPEND _depends deflash::io)
endif()
deflash_test(test_synthetic SOURCES ${_sources} DEPENDS ${_depends})
