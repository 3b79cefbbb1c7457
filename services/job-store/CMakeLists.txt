add_executable(deflash-job-store main.cpp store_bridge.cpp)
target_link_libraries(deflash-job-store PRIVATE deflash::jobstore deflash::service deflash::io CLI11::CLI11)
deflash_warnings(deflash-job-store)
