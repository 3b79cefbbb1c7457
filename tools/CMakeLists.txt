add_subdirectory(bench)
deflash_add_components(cloud synth-casting synth-seams synth-grind deflash deflashctl deflash-recorder deflash-audit deflash-replay deflash-robot-emulator)
