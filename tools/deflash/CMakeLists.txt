# deflash: the command-line front end of the in-process pipeline.
add_executable(deflash main.cpp)
target_link_libraries(deflash PRIVATE deflash::pipeline CLI11::CLI11)
deflash_warnings(deflash)
