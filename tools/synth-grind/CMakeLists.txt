# deflash-synth-grind: the grinding simulator on the command line (demo, trying deflash verify).
add_executable(deflash-synth-grind synth_grind.cpp)
target_link_libraries(deflash-synth-grind PRIVATE deflash::synthetic deflash::verify deflash::io CLI11::CLI11 nlohmann_json::nlohmann_json)
deflash_warnings(deflash-synth-grind)
