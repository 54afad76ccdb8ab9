"""The nodes' reports (core/reports.py): one typed vocabulary, read back as it was written."""

import math
import pathlib
from types import SimpleNamespace

from bike_lean_ros.core import reports
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

PLANT = reports.PlantReport(
    level=reports.ERROR, message='fallen', time_mode='lockstep', time=2.735, stamp=2735000000,
    ticks=547, finished=False, achieved_factor=3.25, startup=0.81, ticking=0.84,
    lean=-1.047198, rider_lean=0.25, speed=4.5, fall_time=2.731234, resets=1, rejected=2,
    ignored=3, zero_torque=4, late=5, resent=6, failure='')
CONTROLLER = reports.ControllerReport(
    message='lqr', mode='lqr', design_speed=5.5, last_stamp=8000000000, ticks=1601,
    time_went_back=2,
    yaw_rate=-0.2023, yaw_rate_ref=-0.2, speed=6.99, final_yaw_rate_error=-0.0023,
    rms_yaw_rate_error=0.0776, peak_rider_lean_torque=20.118, peak_rear_wheel_torque=20.0,
    peak_steer_torque=0.0)
FOLLOWER = reports.FollowerReport(
    message='completed', points=120, length=155.66, speed=5.0, last_stamp=None, ticks=7000,
    cross_track_error=0.01, heading_error=-0.02, rms_cross_track_error=0.05,
    max_cross_track_error=0.2, completion_time=31.2, rejected_paths=0)


def as_message(report, node='/bike1/plant', level_as_bytes=True):
    """Return a DiagnosticStatus-like object of `report`, as rclpy or rosbags gives it."""
    level = bytes([report.level]) if level_as_bytes else report.level
    return SimpleNamespace(
        name=reports.status_name(node, type(report)), level=level, message=report.message,
        values=[SimpleNamespace(key=k, value=v) for k, v in reports.to_pairs(report)])


@pytest.mark.parametrize('report', [PLANT, CONTROLLER, FOLLOWER], ids=lambda r: r.SUBJECT)
@pytest.mark.parametrize('level_as_bytes', [True, False], ids=['rclpy', 'rosbags'])
def test_every_report_reads_back_as_it_was_written(report, level_as_bytes):
    node, read = reports.read_status(as_message(report, '/bike1/x', level_as_bytes))
    assert node == '/bike1/x' and read == report


def test_missing_and_unreadable_values_read_as_their_defaults():
    values = dict(reports.to_pairs(PLANT))
    del values['ticks']
    values['late ticks'] = 'many'
    values['finished'] = 'maybe'
    read = reports.from_pairs(reports.PlantReport, values)
    assert read.ticks == 0 and read.late == 0 and read.finished is False
    assert read.fall_time == PLANT.fall_time and read.resets == 1
    assert reports.from_pairs(reports.PlantReport, {'fall_time [s]': ''}).fall_time is None


def test_status_names_tell_the_node_and_the_report_and_nothing_else_reads_as_one():
    assert reports.status_name('/plant', reports.PlantReport) == '/plant: bicycle'
    assert reports.parse_name('/ns/controller: tracking') == ('/ns/controller',
                                                              reports.ControllerReport)
    for name in ('/plant: something else', 'bicycle', ': bicycle', '/plant bicycle'):
        assert reports.parse_name(name) is None, name
    array = SimpleNamespace(status=[as_message(PLANT), as_message(CONTROLLER, '/controller'),
                                    SimpleNamespace(name='/aggregator: cpu', level=0,
                                                    message='', values=[])])
    assert [type(r) for _, r in reports.read_array(array)] == [reports.PlantReport,
                                                               reports.ControllerReport]
    assert reports.read_array(array, reports.ControllerReport) == [('/controller',
                                                                    CONTROLLER)]


def test_the_ticking_factor_is_simulated_time_over_the_ticking_window():
    assert PLANT.ticking_factor() == pytest.approx(2.735 / 0.84)
    assert math.isnan(reports.PlantReport().ticking_factor())
    assert PLANT.fallen and not reports.PlantReport().fallen


def test_no_module_outside_core_reports_spells_a_diagnostics_key():
    # Keys that only diagnostics use (plain words like 'ticks' or 'mode' are also CSV
    # columns and JSON keys elsewhere); the status subjects too.
    keys = {f.metadata['key'] for cls in reports.REPORTS.values()
            for f in reports.fields(cls) if 'key' in f.metadata}
    distinctive = sorted(k for k in keys if ' ' in k and k not in (
        'fall_time [s]', 'time [s]', 'speed [m/s]', 'lean [rad]', 'rider_lean [rad]',
        'yaw_rate [rad/s]', 'length [m]'))
    spelled = [f"'{key}'" for key in distinctive] + [f"': {s}'" for s in reports.REPORTS]
    # Not readers: the sweep's CSV columns and the compare table's labels, which share
    # some of the words.
    readers = [p for p in sorted((ROOT / 'bike_lean_ros').rglob('*.py'))
               if p.name not in ('reports.py', 'plots.py') and 'sweep' not in p.parts]
    found = [(str(p.relative_to(ROOT)), key) for p in readers for key in spelled
             if key in p.read_text()]
    assert not found, found


class FakeNode:
    """What bringup's monitor asks of its node: a namespace and a subscription."""

    def __init__(self, namespace='/bike1'):
        self.namespace, self.callback = namespace, None

    def get_namespace(self):
        return self.namespace

    def create_subscription(self, message_type, topic, callback, depth):
        self.callback = callback


def plant_array(node, **values):
    """Return a DiagnosticArray-like message of a plant's report."""
    return SimpleNamespace(status=[as_message(reports.PlantReport(**values), node)])


def test_the_monitor_counts_a_plant_that_stands_still_and_not_one_that_waits_or_pauses():
    from bike_lean_ros.bringup.monitor import Monitor
    now = [0.0]
    node = FakeNode()
    monitor = Monitor(node, stall_timeout=2.0, clock=lambda: now[0])
    node.callback(plant_array('/bike1/plant', message='waiting for the controller'))
    now[0] = 10.0
    assert monitor.check_stall(now[0]) is None                 # waiting is not a stall
    for stamp in range(1, 4):                                  # ticking: time moves
        now[0] += 1.0
        node.callback(plant_array('/bike1/plant', message='OK', time=stamp, stamp=stamp))
        assert monitor.check_stall(now[0]) is None
    now[0] += 2.5                                              # it stands still
    line = monitor.check_stall(now[0])
    assert line == ('bringup: warning: /bike1/plant stands still at t = 3.000 s: its '
                    'simulation time has not advanced for 2.5 s wall (OK)')
    assert monitor.check_stall(now[0] + 1.0) is None           # said once a stall
    now[0] += 1.5
    assert monitor.stall_count(now[0]) == (1, 4.0)             # still going
    node.callback(plant_array('/bike1/plant', message='OK', time=4.0, stamp=4))
    assert monitor.stall_count(now[0] + 9.0) == (1, 4.0)       # it ended
    node.callback(plant_array('/bike1/plant', message='paused', time=4.0, stamp=4))
    now[0] += 10.0
    assert monitor.check_stall(now[0]) is None                 # paused is not a stall
    node.callback(plant_array('/other/plant', message='OK', time=9.0, stamp=9))
    assert monitor.plant.time == 4.0                           # another graph's plant


def test_the_monitor_counts_the_start_up_from_bringups_start_to_tick_0():
    from bike_lean_ros.bringup.monitor import Monitor
    now = [100.0]                 # bringup started at 100.0
    node = FakeNode()
    monitor = Monitor(node, clock=lambda: now[0])
    now[0] = 100.5
    node.callback(plant_array('/bike1/plant', message='waiting', startup=0.2))
    assert monitor.startup(now[0] - 100.0) == 0.2     # the plant's own, until it steps
    now[0] = 101.5                # tick 0 at 101.2: the report came 0.3 s after it
    node.callback(plant_array('/bike1/plant', message='OK', ticks=60, ticking=0.3,
                              startup=0.4))
    now[0] = 103.0
    assert monitor.startup(now[0] - 100.0) == pytest.approx(1.2)
    node.callback(plant_array('/bike1/plant', message='OK', ticks=400, ticking=1.8))
    assert monitor.startup(now[0] - 100.0) == pytest.approx(1.2)    # taken once
