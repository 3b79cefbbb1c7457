add_executable(deflash-synth-seams synth_seams.cpp)
target_link_libraries(deflash-synth-seams PRIVATE deflash::synthetic deflash::profile deflash::io nlohmann_json::nlohmann_json
                                                  CLI11::CLI11)
deflash_warnings(deflash-synth-seams)
