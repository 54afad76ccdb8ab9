"""
bringup's monitor: follows the reports of one graph's nodes for the progress and the summary.

It reads the plant's, the controller's and the path follower's diagnostics (1 Hz and on
change: it is not on the per-tick path) through `core.reports`, tells when the run is
finished, and notices a plant whose simulation time stands still (a stall) and a plant that
stopped because another graph shares its namespace and domain (`spoiled`: the summary then
gives no figures, none of them being this run's alone).
"""

import math
import time

from bike_lean_ros.bringup import path_run
from bike_lean_ros.core import reports, topics

DEFAULT_STALL_TIMEOUT = 2.0   # [s wall] simulation time standing still this long is a stall


class Monitor:
    """Follows the plant's, the controller's and the follower's reports of one graph."""

    def __init__(self, node, stall_timeout=DEFAULT_STALL_TIMEOUT, clock=time.monotonic,
                 external=False):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node = node
        self.namespace = node.get_namespace().rstrip('/')
        self.plant = reports.PlantReport(message='starting')
        self.controller = reports.ControllerReport()
        self.follower = None    # the path follower's report (bringup --path)
        self.external = external   # the controller is the user's: it reports nothing
        self.stall_timeout = stall_timeout
        self.stalls = []        # wall seconds that each stall that ended lasted
        self.stalling = False   # the plant stands still now, past stall_timeout
        self.clock = clock
        self.moved = clock()    # wall time at which simulation time last moved
        self.tick0 = None       # wall time of the plant's tick 0, once it has stepped
        self.spoiled = ''       # another graph shares the namespace: the plant's line
        node.create_subscription(DiagnosticArray, 'diagnostics', self.on_diagnostics, 100)

    def follow_recorder(self):
        """Follow how far the run's recorder has written (`recorder/progress`, ns)."""
        from builtin_interfaces.msg import Time
        from bike_lean_ros.ros.messages import nanoseconds_of
        self.recorded = -1      # [ns] every per-tick topic is written up to this stamp
        self.node.create_subscription(
            Time, topics.PROGRESS,
            lambda msg: setattr(self, 'recorded', max(self.recorded, nanoseconds_of(msg))),
            topics.BY_NAME[topics.PROGRESS].depth)

    def on_diagnostics(self, msg):
        for name, report in reports.read_array(msg):
            if name != f'{self.namespace}/{NODE_OF[type(report)]}':
                continue           # another graph's, or another node's
            if isinstance(report, reports.PlantReport):
                if (report.stamp, report.message) != (self.plant.stamp, self.plant.message):
                    now = self.clock()
                    if self.stalling:
                        self.stalls.append(now - self.moved)
                        self.stalling = False
                    self.moved = now
                self.spoiled = self.spoiled or report.conflict
                if self.tick0 is None and report.ticks > 0:
                    self.tick0 = self.clock() - report.ticking   # tick 0 to its last step
                self.plant = report
            elif isinstance(report, reports.ControllerReport):
                self.controller = report
            else:
                self.follower = report

    def sim_time(self):
        """Return the plant's simulation time [s] (0 before it reported)."""
        return self.plant.time

    def finished(self):
        """Return whether the last tick was answered and the controller reported on it."""
        return self.plant.finished and (self.external
                                        or self.controller.last_stamp == self.plant.stamp)

    def started(self):
        """Return whether the plant has reported its tick 0 (its start gate opened)."""
        return not self.plant.message.startswith(('starting', 'waiting'))

    def fell(self):
        """Return the fall time [s] the plant reported, or None."""
        return self.plant.fall_time

    def check_stall(self, now):
        """Return a line if the plant's time has just stood still for stall_timeout."""
        p = self.plant
        still = now - self.moved
        if (self.stalling or still < self.stall_timeout or p.finished
                or p.message == 'paused' or not self.started()):
            return None
        self.stalling = True
        return (f'bringup: warning: {self.namespace}/plant stands still at t = {p.time:.3f} s: '
                f'its simulation time has not advanced for {still:.1f} s wall '
                f'({p.message})')

    def stall_count(self, now=None):
        """Return (the number of stalls, the longest [s wall]), one still going included."""
        now = self.clock() if now is None else now
        stalls = self.stalls + ([now - self.moved] if self.stalling else [])
        return len(stalls), max(stalls, default=0.0)

    def progress(self, wall):
        """Return the one-line progress of the run."""
        t = self.sim_time()
        return (f'  t = {t:8.3f} s  x{t / wall if wall > 0 else math.nan:5.2f} real time  '
                f'speed {self.plant.speed:6.3f} m/s  yaw rate '
                f'{self.controller.yaw_rate:+.4f} rad/s  {self.plant.message}')

    def startup(self, wall):
        """
        Return the wall seconds from bringup's start to tick 0, of a run `wall` s so far.

        Taken by this monitor (the plant's own figure counts from its construction, which
        comes after the other nodes'); the plant's own until it has stepped.
        """
        if self.tick0 is None:
            return self.plant.startup
        return wall - (self.clock() - self.tick0)

    def summary(self, wall):
        """Return a one-screen summary of the run (REP 103 signs)."""
        if self.spoiled:
            return ('bike_lean_ros run summary: no figures, the run is spoiled\n'
                    f'  {self.namespace}/plant: {self.spoiled}')
        p, c = self.plant, self.controller
        fall = self.fell()
        fell = ('no' if fall is None else f'yes, at t = {fall:.4f} s (lean '
                f'{p.lean:+.4f} rad, rider lean {p.rider_lean:+.4f} rad)')
        if p.failure:
            fell += f': {p.failure}'
        stalls, longest = self.stall_count()
        tracking = [f'  controller          {"external":>10}  (yours: its figures are its own)'
                    ] if self.external else [
            f'  final yaw rate      {c.yaw_rate:10.4f} rad/s (reference '
            f'{c.yaw_rate_ref:.4f}, REP 103: positive turns left)',
            f'  yaw-rate error      {c.final_yaw_rate_error:10.4f} rad/s '
            f'final, {c.rms_yaw_rate_error:.4f} rad/s RMS over {c.ticks} states '
            f'to t = {(c.last_stamp or 0) * 1e-9:.3f} s',
            f'  peak torques        {c.peak_rider_lean_torque:10.3f} N m '
            f'rider lean, {c.peak_rear_wheel_torque:.3f} N m rear wheel']
        return '\n'.join([
            'bike_lean_ros run summary',
            f'  simulated time      {p.time:10.3f} s in {p.ticking:.2f} s wall of ticking '
            f'(x{p.ticking_factor():.2f} real time; {p.ticks} ticks, {p.time_mode or "?"})',
            f'  wall time           {wall:10.2f} s in all (start-up to tick 0 '
            f'{self.startup(wall):.2f} s)',
            f'  fell                {fell}',
            f'  final speed         {p.speed:10.4f} m/s'] + tracking + [
            f'  zero-torque ticks   {p.zero_torque:>10}  (late ticks {p.late}, re-sent '
            f'states {p.resent}, ignored commands {p.ignored}, rejected {p.rejected})',
            f'  stalled             {stalls:>10}  (longest {longest:.1f} s wall)']
            + ([f'  peak steer torque   {c.peak_steer_torque:10.3f} N m']
               if c.peak_steer_torque > 0.0 else [])
            + ([f'  time went back      {c.time_went_back:>10}  (the controller reset its law '
                'each time: a plant restarted)'] if c.time_went_back else [])
            + ([path_run.summary_line(self.follower)] if self.follower else []))

    def summary_line(self, wall):
        """Return the summary on one line, led by the graph's namespace (for a fleet)."""
        if self.spoiled:
            return f'{self.node.get_namespace()}: spoiled, no figures: {self.spoiled}'
        p, c = self.plant, self.controller
        fall = self.fell()
        fell = 'no' if fall is None else f'at {fall:.3f} s'
        return (f'{self.node.get_namespace()}: t {p.time:.3f} s (x{p.ticking_factor():.2f} '
                f'real time), fell {fell}, speed {p.speed:.3f} m/s, yaw rate '
                f'{c.yaw_rate:+.4f} rad/s (ref {c.yaw_rate_ref:+.4f}), yaw-rate error RMS '
                f'{c.rms_yaw_rate_error:.4f} rad/s, peak torques '
                f'{c.peak_rider_lean_torque:.2f} / {c.peak_rear_wheel_torque:.2f} N m, '
                f'zero-torque ticks {p.zero_torque}')


# The node whose report each report class is, within one graph's namespace.
NODE_OF = {reports.PlantReport: 'plant', reports.ControllerReport: 'controller',
           reports.FollowerReport: 'path_follower'}
