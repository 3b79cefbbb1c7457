# A Universal Robots UR5e cell for the emulated robot (deploy/cell up --robot-emulator ur, docs/robots.md):
# the scanner's origin 450 mm in front of the robot's base and 150 mm below it, its x along the robot's -y.
# Not a calibrated cell: replace it with your cell's hand-eye calibration.
id: "example UR5e cell, not calibrated"
T_scan_to_base: [ 0, 1,  0,  450,
                 -1, 0,  0,    0,
                  0, 0,  1, -150,
                  0, 0,  0,    1 ]
robot: ur5e
tool:
  T_flange_to_tcp: [1, 0, 0, 0,
                    0, 1, 0, 0,
                    0, 0, 1, 150,
                    0, 0, 0, 1]
  wheel_radius_mm: 25
  mass_kg: 3
