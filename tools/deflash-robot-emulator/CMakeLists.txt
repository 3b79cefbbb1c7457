# deflash-robot-emulator: an emulated robot controller on loopback for the demo and the cell (docs/robots.md).
add_executable(deflash-robot-emulator main.cpp)
target_link_libraries(deflash-robot-emulator PRIVATE deflash::controller CLI11::CLI11)
deflash_warnings(deflash-robot-emulator)
