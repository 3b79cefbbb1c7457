# deflash-recorder: the audit recorder (every deflash topic into a hash chain of MCAP files).
add_executable(deflash-recorder main.cpp)
target_link_libraries(deflash-recorder PRIVATE deflash::audit deflash::service deflash::io CLI11::CLI11)
target_compile_definitions(deflash-recorder PRIVATE DEFLASH_CHECKOUT_DIR="${PROJECT_SOURCE_DIR}")
deflash_warnings(deflash-recorder)
