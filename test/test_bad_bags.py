"""Bags whose topics have unexpected message types are refused, naming the topic."""

from cli_util import run, write_bag
import pytest


def _string(text='odd'):
    from rosbags.typesys import get_typestore, Stores
    return get_typestore(Stores.ROS2_JAZZY).types['std_msgs/msg/String'](data=text)


@pytest.mark.parametrize('topic', ['odom', 'joint_states', 'cmd_vel', 'speed_ref',
                                   'reference', 'diagnostics', 'torque_cmd', 'clock'])
@pytest.mark.parametrize('subcommand', ['plot', 'compare', 'replay'])
def test_a_bag_topic_of_an_unexpected_type_is_refused_naming_it(
        tmp_path, topic, subcommand):
    bag = tmp_path / 'bag'
    write_bag(bag, [(f'/{topic}', 'std_msgs/msg/String', _string())])
    args = {'plot': ['plot', bag, '--out', tmp_path / 'out'], 'compare': ['compare', bag],
            'replay': ['replay', bag]}[subcommand]
    result = run(args)
    assert result.returncode == 2, result.stderr[-2000:]
    assert 'Traceback' not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert f'topic /{topic} has type std_msgs/msg/String, expected' in lines[0]


def test_two_topics_with_one_name_are_refused(tmp_path):
    from rosbags.typesys import get_typestore, Stores
    float64 = get_typestore(Stores.ROS2_JAZZY).types['std_msgs/msg/Float64']
    bag = tmp_path / 'bag'
    write_bag(bag, [('/a/speed_ref', 'std_msgs/msg/Float64', float64(data=5.0)),
                    ('/b/speed_ref', 'std_msgs/msg/Float64', float64(data=6.0))])
    result = run(['replay', bag])
    assert result.returncode == 2 and len(result.stderr.splitlines()) == 1, result.stderr
    assert 'both end in speed_ref' in result.stderr
