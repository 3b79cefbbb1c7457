add_executable(deflash-synth-casting synth_casting.cpp)
target_link_libraries(deflash-synth-casting PRIVATE deflash::synthetic CLI11::CLI11)
deflash_warnings(deflash-synth-casting)
