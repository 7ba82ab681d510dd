"""The models the simulator integrates: rotations, the plant (4)-(7) and its faults, the rotors and
their allocation, fault and disturbance time laws, references, sensors, wind."""
