"""
What a graph's process does first (ros/runtime.py).

Type supports load without their code generator, and the participant's discovery is noted
the moment the participant is up.

Each check runs in a fresh interpreter, where nothing is imported yet.
"""

import json
import subprocess
import sys

from conftest import ROOT
import domains
import pytest

# The type supports of light_type_supports, then a message's type support and the generator
# itself imported afterwards, as a user's code would.
LIGHT = """
import json, sys
from bike_lean_ros.ros import runtime
if sys.argv[1] == 'first':
    import rosidl_generator_py
runtime.light_type_supports()
seen = {'generator_loaded': runtime.GENERATOR_MODULE in sys.modules,
        'lark': 'lark' in sys.modules, 'em': 'em' in sys.modules,
        'generate_py': hasattr(sys.modules['rosidl_generator_py'], 'generate_py')}
from rclpy.type_support import check_for_type_support
from sensor_msgs.msg import JointState
check_for_type_support(JointState)
seen['type_support'] = JointState._TYPE_SUPPORT is not None
import rosidl_generator_py.generate_py_impl as generator
seen['generator_later'] = callable(generator.generate_py)
print(json.dumps(seen))
"""

# When the monitor's participant is noted as discovering: what was imported by then, and
# whether the time lies inside the node's construction.
DISCOVERING = """
import json, sys, time
import rclpy
from rclpy.signals import SignalHandlerOptions
from bike_lean_ros.ros import runtime
note = runtime.note_discovering
loaded = []
def noting(context):
    loaded.append('service_msgs.msg' in sys.modules)
    return note(context)
runtime.note_discovering = noting
context = rclpy.Context()
rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
before = time.monotonic()
node = runtime.discovering_node('discovering', context)
after = time.monotonic()
since = runtime.discovering_since(context)
print(json.dumps({'first_noted_with_services_loaded': loaded[0],
                  'inside': before <= since <= after, 'name': node.get_name()}))
node.destroy_node()
context.try_shutdown()
"""


def run_fresh(script, *args, env=None):
    result = subprocess.run([sys.executable, '-c', script, *args], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def test_type_supports_load_without_the_code_generator_which_still_imports_later():
    seen = run_fresh(LIGHT, 'fresh')
    assert seen == {'generator_loaded': False, 'lark': False, 'em': False,
                    'generate_py': False, 'type_support': True, 'generator_later': True}


def test_a_generator_package_already_imported_stays_as_it_was():
    seen = run_fresh(LIGHT, 'first')
    assert seen['generator_loaded'] and seen['generate_py'] and seen['type_support'], seen


@pytest.mark.graph
def test_the_participant_is_noted_discovering_before_the_nodes_type_supports_load():
    seen = run_fresh(DISCOVERING, env=domains.ros_env())
    assert seen == {'first_noted_with_services_loaded': False, 'inside': True,
                    'name': 'discovering'}
