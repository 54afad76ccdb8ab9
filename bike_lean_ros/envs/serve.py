"""
`python -m bike_lean_ros.envs.serve module:callable`: a policy as the graph's own controller.

Beside `bike-lean-bringup --controller external` it answers each tick's state with the
torques of `policy(observation) -> action`, the observation built from the tick's
joint_states, odom and (in lockstep) stamped reference exactly as the environment builds
it (the same states, signs and reference shaping: `spec.py`), the action clipped to the
same limits, so that in lockstep the graph's run of a policy is the environment's rollout
tick for tick (to the rounding of the messages: 1e-9, tested). `module:callable` names the
policy; a class there (`bike_lean_ros.envs:LQRPolicy`) is built with the environment first.

    python -m bike_lean_ros.envs.serve bike_lean_ros.envs:LQRPolicy
    python -m bike_lean_ros.envs.serve my_policies:residual --task TrackYawRate

A policy that returns no usable action for a tick gets that tick answered with zero torque
and one warning. A node of ros/ in its layer: the only module of envs/ that imports rclpy.
"""

import argparse
import importlib
import sys

from bike_lean_ros.core.errors import EXIT_BAD_INPUT, one_line
from bike_lean_ros.envs import spec
from bike_lean_ros.ros import external
import numpy as np

NODE = 'policy_server'


def load_policy(text, env):
    """Return the policy `module:callable` names (a class: built with `env`); EnvError."""
    module_name, _, name = str(text).partition(':')
    if not module_name or not name:
        raise spec.EnvError(f'policy: {text!r}: expected module:callable')
    try:
        module = importlib.import_module(module_name)
    except Exception as error:    # noqa: B902 - whatever the user's module raises, one line
        raise spec.EnvError(f'policy: {text}: cannot import {module_name}: '
                            f'{one_line(error)}') from None
    policy = module
    for part in name.split('.'):
        policy = getattr(policy, part, None)
    if policy is None or not callable(policy):
        raise spec.EnvError(f'policy: {text}: {module_name} has no callable {name}')
    return policy(env) if isinstance(policy, type) else policy


def environment(args):
    """Return the single environment of the options (the task the policy was made for)."""
    from bike_lean_ros.envs import single
    inputs = None if args.inputs is None else tuple(args.inputs.split(','))
    return getattr(single, args.task)(bicycle=args.bicycle, rate=args.rate, inputs=inputs)


def observation_of(task, shaping, joints, odom, reference):
    """Return the observation of a tick's messages, as the environment makes it."""
    x, z = external.state_from_messages(joints, odom)
    r = None
    if task.name == 'TrackYawRate':
        r, _ = shaping.update(yaw_rate=reference.twist.angular.z,
                              speed=reference.twist.linear.x)
    return spec.observation(task, x, z[0], r)


def node_class(env, policy):
    """Return the class of the server node of a policy (rclpy imported here)."""
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    task = env.unwrapped.task

    class PolicyServer(Node):
        """Answers every state of the plant once with the policy's torques."""

        def __init__(self):
            super().__init__(NODE)
            self.shaping = task.shaping()
            self.msgs, self.answer, self.references, self.warned = {}, None, {}, False
            self.torque_pub = self.create_publisher(JointState, 'torque_cmd',
                                                    external.TORQUE_QUEUE)
            for topic, kind in (('joint_states', JointState), ('odom', Odometry),
                                ('reference', TwistStamped)):
                self.create_subscription(kind, topic, lambda m, t=topic: self.step(t, m), 100)
            self.get_logger().info('waiting for the plant (bike-lean-bringup --controller '
                                   'external --mode lockstep)')

        def step(self, topic, msg):
            """Answer a tick once its joint_states, odom and reference have come."""
            if topic == 'reference':
                self.references[external.stamp_of(msg)] = msg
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
            needs_reference = task.name == 'TrackYawRate'
            if needs_reference and stamp not in self.references:
                return                    # lockstep: wait for this tick's reference
            observation = observation_of(task, self.shaping, joints, odom,
                                         self.references.pop(stamp, None))
            self.answer = external.torque_message(joints.header.stamp,
                                                  self.torques(observation), task.inputs)
            self.torque_pub.publish(self.answer)

        def torques(self, observation):
            try:
                action = task.saturate(task.check_action(policy(observation)))
            except Exception as error:  # noqa: B902 - the policy's fault: zero, said once
                if not self.warned:
                    self.get_logger().warning(f'the policy gave no usable action '
                                              f'({one_line(error)}): zero torque')
                    self.warned = True
                action = np.zeros(len(task.inputs))
            return spec.plant_torques(task, action)
    return PolicyServer


def main(argv=None):
    """Run the server until Ctrl-C; a bad policy or option: one line, exit 2."""
    parser = argparse.ArgumentParser(prog='python -m bike_lean_ros.envs.serve',
                                     description='a policy as the external controller')
    parser.add_argument('policy', help='module:callable, policy(observation) -> action (a '
                        'class: built with the environment, as LQRPolicy)')
    parser.add_argument('--task', choices=spec.TASKS, default='TrackYawRate')
    parser.add_argument('--bicycle', default=None, help='bicycle file (default: the '
                        "package's)")
    parser.add_argument('--rate', type=float, default=200.0, help='control rate [Hz]')
    parser.add_argument('--inputs', default=None, help='the torques, comma-separated '
                        "(default: the task's)")
    args = parser.parse_args(argv)
    try:
        env = environment(args)
        policy = load_policy(args.policy, env)
    except spec.EnvError as error:
        print(f'{parser.prog}: error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    return external.run(node_class(env, policy))


if __name__ == '__main__':
    sys.exit(main())
