"""The mock PX4 autopilot: link, mission protocol, kinematics, battery, faults."""
