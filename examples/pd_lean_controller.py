"""
A hand-tuned PD controller as your own controller node: it rides upright, and that is all.

Beside `bike-lean-bringup --controller external` it answers each tick's state at once with
a rider lean torque of a PD law on the frame's lean and lean rate (and on the rider's own
lean, which the law must hold too: the upper body sits on a free hinge) and a rear wheel
torque of a P law on speed towards the latest speed_ref. It ignores the yaw rate
reference. The handshake: docs/your-controller.md.
"""

from bike_lean_ros.ros import external
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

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
    """Answers every state of the plant once, at once."""

    def __init__(self):
        super().__init__('pd_lean_controller')
        self.radius = external.rear_wheel_radius()
        self.msgs, self.answer, self.speed = {}, None, None
        self.torque_pub = self.create_publisher(JointState, 'torque_cmd', external.TORQUE_QUEUE)
        for topic, kind in (('joint_states', JointState), ('odom', Odometry)):
            self.create_subscription(kind, topic, lambda m, t=topic: self.step(t, m), 10)
        self.create_subscription(Float64, 'speed_ref', self.on_speed, 10)
        self.get_logger().info('waiting for the plant (bike-lean-bringup --controller external)')

    def on_speed(self, msg):
        self.speed = msg.data     # [m/s]

    def step(self, topic, msg):
        """Answer a tick once its joint_states and odom (one stamp) have come."""
        self.msgs[topic] = msg
        joints, odom = self.msgs.get('joint_states'), self.msgs.get('odom')
        if odom is None or joints is None or (stamp := external.stamp_of(joints)) != \
                external.stamp_of(odom):
            return
        if self.answer is not None and external.stamp_of(self.answer) == stamp:
            if topic == 'odom':   # the plant sent an unanswered state again
                self.torque_pub.publish(self.answer)
            return
        x, z = external.state_from_messages(joints, odom)
        if self.speed is None:    # no speed reference yet: hold the speed of the first state
            self.speed = -z[1] * self.radius
        wheel_rate_ref = external.speed_to_rear_wheel_rate(self.speed, self.radius)
        self.answer = external.torque_message(joints.header.stamp, torques(x, wheel_rate_ref))
        self.torque_pub.publish(self.answer)


if __name__ == '__main__':
    external.run(PDController)
