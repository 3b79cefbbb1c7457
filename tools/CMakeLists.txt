add_subdirectory(bench)
deflash_add_components(cloud synth-casting deflash deflashctl deflash-recorder deflash-audit deflash-replay)
