"""MAVLink side: plan -> mission items, mission file formats, upload and monitoring, the mock autopilot."""
