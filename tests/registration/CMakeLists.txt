add_library(deflash_registration_test_parts STATIC test_parts.cpp)
target_link_libraries(deflash_registration_test_parts PUBLIC deflash::geometry)
deflash_warnings(deflash_registration_test_parts)

deflash_test(test_registration SOURCES registration_test.cpp
  DEPENDS deflash::registration deflash_registration_test_parts OpenMP::OpenMP_CXX)

# Accuracy/speed sweep over random poses, run by hand (not a test):
#   registration_sweep [seeds=20] [scan_points=600000] [reference_points=200000] [first_seed=1]
add_executable(registration_sweep registration_sweep.cpp)
target_link_libraries(registration_sweep PRIVATE deflash::registration deflash_registration_test_parts)
deflash_warnings(registration_sweep)

# On the project's synthetic castings.
deflash_test(test_registration_casting SOURCES casting_test.cpp DEPENDS deflash::registration deflash::synthetic)
