add_subdirectory(bench)
deflash_add_components(cloud synth-casting synth-seams deflash deflashctl deflash-recorder deflash-audit deflash-replay deflash-robot-emulator)
