"""
bringup: start one run's graph (plant, controller, reference) and follow it to a summary.

`launch` is not on the package index, so this package does its job. By default the three
nodes run in one process on one executor, as an rclcpp component container runs its
components (`--processes one`); `--processes per-node` starts each as `python -m
bike_lean_ros.ros.nodes.<node>`. Either way every node gets `--ros-args --params-file
<params>/bicycle.yaml --params-file <params>/controller.yaml --params-file
<params>/<node>.yaml -p time_mode:=<mode>`, under the namespace given.

A monitor node follows the plant's and the controller's diagnostics (1 Hz and on change:
it is not on the per-tick path) for the progress line and the summary; the run ends when the
plant reports that its last tick was answered (`--duration`, or an end a replay or a user
set). SIGINT or SIGTERM ends the run at the plant's current tick, prints its summary and
exits 0; a node that dies stops the rest and exits 1 naming it; `--fail-on-fall` exits 3 if
the bicycle fell. `--record PATH` also runs the recorder node in a process of its own (a
rosbag2 bag at PATH, stopped last so that it keeps all the others sent); `--no-reference`
leaves the references to another publisher (`bike-lean replay`). `--controller MODE`
selects the controller's mode (`external`: no controller node, yours answers:
docs/your-controller.md); `--path FILE` runs the path_follower in place of the reference
node. The markers node always runs in a process of its own, so that its two subscriptions
per tick stay off the graph's interpreter (`--no-markers`: not at all). `--bicycles N` /
`--fleet FILE` run a fleet.

Its rooms, one concern each:

- `options`: the parser and the run it describes, checked once (`RunDescription`, whose
  fields are the parser's options);
- `arguments`: what each node of the run gets (its ROS arguments, the plant's start gate
  and end, the recorder's topics to wait for), from the run and the graph's table;
- `processes`: the nodes started as processes of their own, and how they are stopped;
- `graph`: `Graph`, the nodes of one run, built here or spawned, and how a run ends;
- `monitor`: the reports of one graph, the progress line and the summary;
- `main`: the entry point (`bringup`, `bike-lean-bringup`): start, follow, stop, summary;
- `path_run`, `fleet`, `live_view`, `bicycle_choice`: `--path`, `--bicycles`/`--fleet`,
  `--view`, `--bicycle`/`--rider`.
"""
