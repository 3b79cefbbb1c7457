# Scanner-to-robot calibration of a grinding cell (read by robot-gateway and by `deflash run --calibration`).
# Frames: T_a_to_b maps coordinates in frame a to frame b (p_b = T * p_a); row-major 4x4, translation in mm.
#   scan        the scanner's frame, in which the pipeline fits the path
#   base        the robot's base frame
#   workobject  the user frame of the program's wobjdata (default identity: targets in the base frame)
# This example: the scanner looks down from 900 mm in front of the robot, its x along the robot's -y.
# Replace it with your cell's hand-eye calibration; the rotation must be orthonormal to 1e-6.
id: "example cell, not calibrated"
T_scan_to_base: [ 0, 1,  0,  900,
                 -1, 0,  0,    0,
                  0, 0,  1, -150,
                  0, 0,  0,    1 ]
# With a robot model the run plans the grinding process, checks reach and writes the program in the
# language of robot.program_format (pipeline.example.yaml). Models: ur5e, ur10e, irb4600-60-2.05,
# kr6-r700-sixx (its limits unverified, docs/process.md).
# The base pose in the scanner frame is inverse(T_scan_to_base); the robot's base frame is the controller's.
# robot: irb4600-60-2.05
# tool:
#   T_flange_to_tcp: [1, 0, 0, 0,        # the TCP (wheel contact point) in the flange frame, mm;
#                     0, 1, 0, 0,        # its z points into the part
#                     0, 0, 1, 250,
#                     0, 0, 0, 1]
#   wheel_radius_mm: 25
#   mass_kg: 3
# fixture:                               # a box the collision check keeps the arm and tool away from
#   T_fixture_to_base: [1, 0, 0, 900, 0, 1, 0, 0, 0, 0, 1, -300, 0, 0, 0, 1]
#   size_mm: [400, 400, 300]
