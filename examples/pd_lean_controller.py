"""
A hand-tuned PD controller as your own controller node: it rides upright, and that is all.

Beside `bike-lean-bringup --controller external` it answers each tick's state with
a rider lean torque of a PD law on the frame's lean and lean rate (and on the rider's own
lean, which the law must hold too: the upper body sits on a free hinge) and a rear wheel
torque of a P law on speed towards the speed reference. It ignores the yaw rate
reference. The handshake: docs/your-controller.md.
"""

from bike_lean_ros.ros import external
import numpy as np
from rclpy.node import Node

# Gains on the paper's states (external.STATES order) [N m/rad, N m s/rad], tuned by hand
# on the linear model at 6 to 7 m/s: closed-loop poles left of -1.2 /s.
LEAN, LEAN_RATE, RIDER_LEAN, RIDER_LEAN_RATE = 200.0, 10.0, 100.0, 20.0
SPEED = 10.0     # [N m s/rad] rear wheel torque per rad/s of rear wheel rate error


def torques(x, wheel_rate_ref):
    """Return (rider lean, rear wheel) torques [N m] of the state x, model signs."""
    s = dict(zip(external.STATES, x))
    rider = -(LEAN * s['lean'] + LEAN_RATE * s['lean_rate'] + RIDER_LEAN * s['rider_lean']
              + RIDER_LEAN_RATE * s['rider_lean_rate'])
    return np.array([rider, SPEED * (wheel_rate_ref - s['rear_wheel_rate'])])


class PDController(Node):
    """Answers every state of the plant once, as soon as it may."""

    def __init__(self):
        super().__init__('pd_lean_controller')
        # r: the tick's reference in lockstep, else the latest speed_ref (before one comes,
        # the first state's speed held); the handshake: docs/your-controller.md.
        external.answer_ticks(self, lambda x, z, r: torques(x, r[1]))
        self.get_logger().info('waiting for the plant (bike-lean-bringup --controller external)')


if __name__ == '__main__':
    external.run(PDController)
