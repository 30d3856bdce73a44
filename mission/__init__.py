"""MAVLink side: plan -> mission items, mission file formats, upload and monitoring, the mock autopilot.

- `plan`: the plain plan structure flown (`MissionPlan` of `GeoSortie`s), built from a planner evaluation
- `items`: typed mission items and their one conversion to MISSION_ITEM_INT (`RawItem`)
- `build`: one mission per sortie; `energy`, `checks`: what is verified before anything is sent
- `export`: QGroundControl `.plan`, WPL 110, GeoJSON
- `vehicle`: the MAVSDK link (verified upload, arm and start, follow); `dispatch`, `store`: fly a whole
  plan sortie after sortie, resumably
- `mock`: a mock PX4 quadrotor (pymavlink) with fault injection
"""
