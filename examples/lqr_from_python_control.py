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
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64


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
        self.radius = external.rear_wheel_radius()
        self.msgs, self.answer, self.references, self.latest = {}, None, {}, {}
        self.torque_pub = self.create_publisher(JointState, 'torque_cmd', external.TORQUE_QUEUE)
        for topic, kind in (('joint_states', JointState), ('odom', Odometry),
                            ('reference', TwistStamped)):
            self.create_subscription(kind, topic, lambda m, t=topic: self.step(t, m), 100)
        for topic in ('yaw_rate_ref', 'speed_ref'):     # [rad/s] REP 103, [m/s]
            self.create_subscription(Float64, topic, lambda m, t=topic: self.latest.update(
                {t: m.data}), 10)
        self.get_logger().info('waiting for the plant (bike-lean-bringup --controller external)')

    def step(self, topic, msg):
        """Answer a tick once its joint_states and odom (in lockstep: and r) have come."""
        if topic == 'reference':      # lockstep: the reference of a tick, sent ahead
            self.references[external.stamp_of(msg)] = external.reference_from_message(
                msg, self.radius)
        else:
            self.msgs[topic] = msg
        joints, odom = self.msgs.get('joint_states'), self.msgs.get('odom')
        if odom is None or joints is None or (stamp := external.stamp_of(joints)) != \
                external.stamp_of(odom):
            return
        if self.answer is not None and external.stamp_of(self.answer) == stamp:
            if topic == 'odom':       # the plant sent an unanswered state again
                self.torque_pub.publish(self.answer)
            return
        if stamp not in self.references and self.count_publishers('reference'):
            return                    # lockstep: wait for this tick's reference
        x, z = external.state_from_messages(joints, odom)
        r = self.references.pop(stamp, None)
        if r is None:                 # not lockstep: the latest (no speed yet: hold it)
            r = external.reference(self.latest.get('yaw_rate_ref', 0.0),
                                   self.latest.get('speed_ref'), self.radius, hold=z[1])
        torques = -self.k @ x + self.feedforward @ np.asarray(r)
        self.answer = external.torque_message(joints.header.stamp, torques)
        self.torque_pub.publish(self.answer)


if __name__ == '__main__':
    external.run(LQRController)
