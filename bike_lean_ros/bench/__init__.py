"""
`bike-lean bench`: one table of how fast and how steady the simulator is on this machine.

Every figure is measured in the same run, each timing beside a reference measured alongside
it (or, where the reference is a definition such as real time, that definition), and the
ratio of the two:

1. the state derivative against a `sympy.lambdify(..., cse=True)` evaluation of the same
   equations of motion, freshly derived with `codegen.generate_eom.derive()` (nothing is
   cached across runs), both through the same numeric elimination;
2. the 8 s paper scenario without ROS (lqr at 200 Hz), one LQR design, the 91-point
   gain schedule;
3. the 10 s torque-free simulation of the rigid-rider bicycle at 5 m/s;
4. the lockstep graph (bringup, one process on EventsExecutor, the default): wall time per
   control tick against the bare rclpy round trip of one JointState between two processes
   on EventsExecutor (and on SingleThreadedExecutor, for context; the graph on that
   executor and with a process per node too); the wall time of `bash scripts/main`
   (`bringup --mode lockstep --duration 8`) and of a 60 s run, start-up included, against
   real time; the start-up, bringup's start to the plant's first tick; the 8 s lockstep
   bringup as a whole process against `bike-lean simulate --controller lqr --duration 8`
   (the same physics and control without ROS), run in turn, the median of the pairs'
   ratios;
5. the paced graph at 200 Hz, quiet and beside two CPU-bound processes (the achieved real
   time factor, falls, zero-torque and late ticks), and the realtime graph: late ticks and
   jitter of its /clock against a bare rclpy 200 Hz wall timer in its own process,
   measured the same way;
6. the whole graph's resident memory (one process: bringup's; a process per node for
   comparison) and CPU per simulated second, of the one process and of each node's own;
7. how cost grows with control rate and duration (and a log-log PNG with --out);
8. the start of the command line: `bike-lean --help` against `python -c 'import rclpy'`;
9. the markers node's cost (lockstep with and without it), a fleet (`bringup --bicycles
   N`: lockstep ticks per second against N, and PNG; how many bicycles hold paced at a
   real-time factor >= 0.98 each; target 3) and the sweep on Dask (runs/s on 1 and 2
   workers, overhead per run against the bare loop): `bench/fleet.py`, also alone as
   `python -m bike_lean_ros.bench.fleet`;
10. the learning environments (`bench/learning.py`, also alone as `python -m
   bike_lean_ros.bench.learning`): bicycle-steps per second of the native vector
   environment for N = 1, 64, 1024, 8192 beside Gymnasium's SyncVectorEnv of the single
   environment, the compiled loop of one bicycle times the cores, and Gymnasium's CartPole
   vector environment; a single environment's step against that loop's tick; the memory
   per bicycle.

`--soak` adds the 10-minute realtime soak (random seeded cmd_vel references,
memory sampled every 10 s). ROS processes run with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
(unless set) in the ROS_DOMAIN_ID of the environment (default 0), and are always stopped
by their process ids. The references of items 4-6 are bare rclpy processes (HELPER: rclpy
and the message packages only, none of this package). `--quick` and `--graph-seconds`
shorten the graph runs.
"""
