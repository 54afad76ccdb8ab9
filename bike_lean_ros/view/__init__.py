"""
The live view: the bicycle in 3D beside its plots, in Rerun's web viewer (docs/viewing.md).

`layout` says what the view shows (shapes, plots, colours: ROS-free and free of Rerun),
`live` starts Rerun's server and logs to it, `bag` shows a recorded bag the same way
(`bike-lean view`). The viewer node (`ros/nodes/viewer.py`) feeds a live graph to it and
bringup starts that node (`bringup/live_view.py`, `--view`).
"""
