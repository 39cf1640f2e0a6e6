#!/usr/bin/env python3
"""Write fixtures/mcap/ros2_markers.mcap: a ROS 2 `mocap4r2_msgs/msg/Markers`
stream written by another implementation (the Python `mcap` and
`mcap-ros2-support` packages), and fixtures/mcap/ros2_markers.json with the
values it was given. Run by hand: pip install mcap mcap-ros2-support.

20 frames at 100 Hz from frame 301; markers T12 and S1 (S1 missing in frame
310, an occlusion), translations in metres; a second, unrelated topic that
spinelab must skip.
"""
import json
import os

from mcap_ros2.writer import Writer

SCHEMA = """std_msgs/Header header
uint32 frame_number
mocap4r2_msgs/Marker[] markers
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: mocap4r2_msgs/Marker
int8 id_type
int32 marker_index
string marker_name
geometry_msgs/Point translation
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
"""

here = os.path.join(os.path.dirname(__file__), "..", "fixtures", "mcap")
t0 = 1_700_000_100_000_000_000  # ns
frames = []
with open(os.path.join(here, "ros2_markers.mcap"), "wb") as f:
    w = Writer(f)
    schema = w.register_msgdef("mocap4r2_msgs/msg/Markers", SCHEMA)
    other = w.register_msgdef("std_msgs/msg/String", "string data\n")
    for k in range(20):
        t = t0 + k * 10_000_000
        markers = [{"id_type": 0, "marker_index": 0, "marker_name": "T12",
                    "translation": {"x": 0.1 + k * 1e-3, "y": -0.8034, "z": 1.2209 - k * 2.5e-4}}]
        if k != 9:
            markers.append({"id_type": 0, "marker_index": 1, "marker_name": "S1",
                            "translation": {"x": 0.05, "y": -0.79 + k / 3e3, "z": 1.01}})
        msg = {"header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "world"},
               "frame_number": 301 + k, "markers": markers}
        w.write_message(topic="/mocap/markers", schema=schema, message=msg, log_time=t, publish_time=t)
        w.write_message(topic="/chatter", schema=other, message={"data": f"hello {k}"}, log_time=t, publish_time=t)
        frames.append({"frame": 301 + k, "stamp_ns": t,
                       "markers": {m["marker_name"]: [m["translation"][a] for a in "xyz"] for m in markers}})
    w.finish()
with open(os.path.join(here, "ros2_markers.json"), "w") as f:
    json.dump({"topic": "/mocap/markers", "rate_hz": 100.0, "frames": frames}, f, indent=1)
    f.write("\n")
