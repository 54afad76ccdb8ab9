"""
The paper's LQR, designed with python-control, as your own controller node.

Beside `bike-lean-bringup --controller external --mode lockstep` it designs u = -K x +
(K F + N) r at 7 m/s on `bike-lean linearize --speed 7 --json` (Q = G' diag(1e4, 1e2) G,
R = I) and answers each tick's state with the tick's stamped `reference` (other modes: the
latest yaw_rate_ref and speed_ref). The handshake: docs/your-controller.md.
"""

import json
import subprocess
import sys

from bike_lean_ros.ros import external
import control
import numpy as np
from rclpy.node import Node


def design(speed=7.0, output_weights=(1e4, 1e2)):
    """Return K and the reference gain K F + N of the paper's LQR at `speed` [m/s]."""
    linearize = [sys.executable, '-m', 'bike_lean_ros', 'linearize', '--speed', str(speed)]
    model = json.loads(subprocess.check_output(linearize + ['--json']))  # bike-lean linearize
    a, b, g = (np.array(model[name]) for name in 'ABG')
    k, _, _ = control.lqr(a, b, g.T @ np.diag(output_weights) @ g, np.eye(b.shape[1]))
    n = a.shape[0]   # [x; u] in steady state = [[A, B], [G, 0]]^-1 [0; r]: F and N
    steady = np.linalg.inv(np.block([[a, b], [g, np.zeros((len(g), b.shape[1]))]]))
    return k, k @ steady[:n, n:] + steady[n:, n:]


class LQRController(Node):
    """Answers every state of the plant once with u = -K x + (K F + N) r."""

    def __init__(self):
        super().__init__('lqr_from_python_control')
        self.k, self.feedforward = design()
        external.answer_ticks(self, self.law)   # the handshake: docs/your-controller.md
        self.get_logger().info('waiting for the plant (bike-lean-bringup --controller external)')

    def law(self, x, z, r):
        """Return the torques of the tick's state x, outputs z and reference r."""
        return -self.k @ x + self.feedforward @ np.asarray(r)


if __name__ == '__main__':
    external.run(LQRController)
