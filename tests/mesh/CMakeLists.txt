deflash_test(test_mesh
  SOURCES stl_test.cpp mesh_test.cpp sampling_test.cpp mesh_surface_test.cpp
  DEPENDS deflash::mesh deflash::io deflash::test_support)
