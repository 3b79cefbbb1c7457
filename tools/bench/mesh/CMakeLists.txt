# Uses the test meshes of tests/mesh (mesh_test_support.hpp, which includes gtest's header).
add_executable(bench_mesh bench_mesh.cpp)
target_include_directories(bench_mesh PRIVATE ${PROJECT_SOURCE_DIR}/tests/mesh)
target_link_libraries(bench_mesh PRIVATE deflash::mesh GTest::gtest)
deflash_warnings(bench_mesh)
