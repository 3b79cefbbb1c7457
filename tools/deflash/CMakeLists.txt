# deflash: the command-line front end of the in-process pipeline.
add_executable(deflash main.cpp verify_command.cpp)
target_link_libraries(deflash PRIVATE deflash::pipeline deflash::seams deflash::verify deflash::io CLI11::CLI11 nlohmann_json::nlohmann_json)
deflash_warnings(deflash)
