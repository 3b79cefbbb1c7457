# Algorithm libraries. None of them knows about DDS except dds/ itself; services glue them together.
add_subdirectory(core)
add_subdirectory(synthetic)
deflash_add_components(io codec dds bus geometry mesh registration segmentation pathfit pipeline)
