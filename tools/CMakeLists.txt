add_subdirectory(bench)
deflash_add_components(cloud)
