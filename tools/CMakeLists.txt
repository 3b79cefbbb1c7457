deflash_add_components(bench demo)
