"""
How well a run tracks its references: the figures of a run's summary, over every tick.

The controller node updates one `Tracking` with each state it answers (and reports it in its
diagnostics); `of_run` computes the same figures from a ROS-free run, so that a lockstep
graph and `sim.closed_loop` give the same summary. Benchmark signs and SI units.
"""

from dataclasses import dataclass
import math


@dataclass
class Tracking:
    """Running figures over the ticks answered so far."""

    ticks: int = 0
    squared_yaw_rate_error: float = 0.0     # [rad^2/s^2] summed over the ticks
    final_yaw_rate_error: float = math.nan  # [rad/s] yaw rate - its reference, last tick
    peak_rider_lean_torque: float = 0.0     # [N m] largest |torque| commanded
    peak_rear_wheel_torque: float = 0.0     # [N m]
    peak_steer_torque: float = 0.0          # [N m] (0 in the modes without it)
    yaw_rate: float = math.nan              # [rad/s] of the last tick
    yaw_rate_ref: float = math.nan          # [rad/s]
    rear_wheel_rate: float = math.nan       # [rad/s]
    rear_wheel_rate_ref: float = math.nan   # [rad/s]

    def update(self, yaw_rate, rear_wheel_rate, reference, torques):
        """Add one tick: measured outputs, the reference (yaw rate, wheel rate), torques."""
        error = yaw_rate - reference[0]
        self.ticks += 1
        self.squared_yaw_rate_error += error * error
        self.final_yaw_rate_error = error
        self.peak_rider_lean_torque = max(self.peak_rider_lean_torque, abs(torques[0]))
        self.peak_rear_wheel_torque = max(self.peak_rear_wheel_torque, abs(torques[1]))
        if len(torques) > 2:
            self.peak_steer_torque = max(self.peak_steer_torque, abs(torques[2]))
        self.yaw_rate, self.rear_wheel_rate = yaw_rate, rear_wheel_rate
        self.yaw_rate_ref, self.rear_wheel_rate_ref = reference[0], reference[1]

    @property
    def rms_yaw_rate_error(self):
        """Return the RMS of yaw rate - reference over the ticks [rad/s] (NaN before any)."""
        return math.sqrt(self.squared_yaw_rate_error / self.ticks) if self.ticks else math.nan


def of_run(run):
    """Return the Tracking of a `sim.Run`, tick by tick as the controller node sees them."""
    tracking = Tracking()
    columns = [run.column(name) for name in (
        'yaw_rate', 'rear_wheel_rate', 'yaw_rate_ref', 'rear_wheel_rate_ref',
        'rider_lean_torque', 'rear_wheel_torque', 'steer_torque')]
    for yaw, wheel, yaw_ref, wheel_ref, rider, rear, steer in zip(*columns):
        tracking.update(float(yaw), float(wheel), (float(yaw_ref), float(wheel_ref)),
                        (float(rider), float(rear), float(steer)))
    return tracking
