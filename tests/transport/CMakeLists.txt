# Two processes on loopback DDS: deflash-cloud send and receive, driven by the test.
if(NOT TARGET deflash-cloud)
  return()  # built only with tools/cloud (and so io, codec, dds, bus)
endif()
deflash_test(test_transport SOURCES cloud_over_bus_test.cpp
  DEPENDS deflash::io deflash::synthetic deflash::test_support TIMEOUT 600)
add_dependencies(test_transport deflash-cloud)
target_compile_definitions(test_transport PRIVATE DEFLASH_CLOUD_EXE="$<TARGET_FILE:deflash-cloud>")
