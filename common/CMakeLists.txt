# Algorithm libraries. None of them knows about DDS except dds/ itself; services glue them together.
# core, geometry and io are the foundation every other library (and the test data) builds on.
add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(io)
add_subdirectory(synthetic)
deflash_add_components(codec mcap audit dds bus mesh registration segmentation pathfit robot kinematics process profile seams pipeline verify evaluation service jobstore controller)
