# deflash-replay: republishes recorded samples, to re-run a job through a cell.
add_executable(deflash-replay main.cpp)
target_link_libraries(deflash-replay PRIVATE deflash::audit deflash::service CLI11::CLI11)
target_compile_definitions(deflash-replay PRIVATE DEFLASH_CHECKOUT_DIR="${PROJECT_SOURCE_DIR}")
deflash_warnings(deflash-replay)
