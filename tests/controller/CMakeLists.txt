# The controller drivers against the emulators, in one process (loopback): each run a second or less.
deflash_test(test_controller SOURCES controller_test.cpp
  DEPENDS deflash::controller deflash::process LABELS controller)
