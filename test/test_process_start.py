"""
What a graph's process does first (ros/runtime.py).

Type supports load without their code generator, the participant's discovery is noted the
moment the participant is up, and a Ctrl-C before a node takes signals ends it quietly.

Each check runs in a fresh interpreter, where nothing is imported yet.
"""

import json
import re
import signal
import subprocess
import sys
import time

from conftest import ROOT
import domains
import pids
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


QUIET = """
import os, signal, sys, time
from bike_lean_ros.core.quick_exit import quiet_interrupt
quiet_interrupt()
os.kill(os.getpid(), signal.SIGINT)
time.sleep(30)
print('not reached')
"""

# What importing the nodes' package does to SIGINT: as `python -m ...nodes.<node>` does, or
# as any other program's import.
NODES_PACKAGE = """
import signal, sys
if sys.argv[1] == 'as-m':
    sys.argv[0] = '-m'
import bike_lean_ros.ros.nodes
print(signal.getsignal(signal.SIGINT) is not signal.default_int_handler)
"""


def test_a_ctrl_c_before_the_node_takes_signals_ends_the_process_quietly():
    result = subprocess.run([sys.executable, '-c', QUIET], cwd=ROOT, capture_output=True,
                            text=True, timeout=60)
    assert (result.returncode, result.stdout, result.stderr) == (0, '', '')


def test_only_a_node_run_as_a_module_makes_sigint_quiet_while_it_imports():
    for how, quiet in (('as-m', 'True'), ('imported', 'False')):
        result = subprocess.run([sys.executable, '-c', NODES_PACKAGE, how], cwd=ROOT,
                                capture_output=True, text=True, timeout=60)
        assert result.stdout.strip() == quiet, (how, result.stderr)


# CPython answers a SIGINT that comes while the interpreter itself starts (its `site` module
# running the .pth files, the ROS wheels' bootstrapper among them; runpy), before any code
# of the package can take the signal, with exit 1 and a traceback of its own frozen frames
# only: a loaded machine stretches that phase past the first moment below
# (docs/robustness.md). A traceback through any file (the package's, a dependency's) fails.


@pytest.mark.graph
def test_a_node_interrupted_at_any_moment_of_its_start_prints_no_traceback():
    # From the interpreter's start to the node spinning; SIGINT before Python handles it
    # ends the process by the signal (-2), after it the node stops (0).
    for delay in (0.05, 0.1, 0.15, 0.2, 0.3, 0.45):
        process = subprocess.Popen([sys.executable, '-m', 'bike_lean_ros.ros.nodes.markers'],
                                   cwd=ROOT, env=domains.ros_env(), stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        try:
            time.sleep(delay)       # when the signal comes: any moment is right
            process.send_signal(signal.SIGINT)
            output, _ = process.communicate(timeout=60)
        finally:
            pids.stop(process)
        if process.returncode == 1 and not re.search(r'File "(?!<frozen )', output):
            continue        # the interpreter's own start, before any code of the package
        assert process.returncode in (0, -signal.SIGINT), (delay, output)
        assert 'Traceback' not in output, (delay, output)
