"""run_figures: Figures 3 and 4 of one run, one drawing for a simulated run and for a bag."""

from bike_lean_ros import sim
from bike_lean_ros.analysis import run_figures
from bike_lean_ros.control import config, modes, scenario
from bike_lean_ros.core import paths
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
import numpy as np
import pytest

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(autouse=True)
def close_figures():
    """Close the figures a test kept open (the real save closes each)."""
    yield
    run_figures.pyplot().close('all')


@pytest.fixture(scope='module')
def run():
    """Return 2 s of the paper's scenario under lqr on the ROS-free loop."""
    parameters = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))
    model = Bicycle(parameters)
    settings = config.load(paths.config_file('controller.yaml'))
    play = scenario.load(paths.config_file('scenarios/paper.yaml'), parameters['rR'])
    play.duration = 2.0
    return sim.closed_loop(model, modes.build(model, settings), play, settings['rate'])


def test_a_simulated_runs_curves_are_its_columns_with_the_torques_at_its_stamps(run):
    curves = run_figures.curves_of_run(run)
    assert set(curves) == set(run_figures.CURVES)
    for name in run_figures.CURVES:
        assert len(curves[name]) == len(run.rows), name
    np.testing.assert_array_equal(curves['torque_time'], run.column('time'))
    np.testing.assert_array_equal(curves['yaw_rate'], run.column('yaw_rate'))


def _drawn(monkeypatch, curves, labels, tmp_path):
    """Draw both figures; return them (kept open) and the PNGs written."""
    figures = []

    def save(fig, path):
        figures.append(fig)
        fig.savefig(path, dpi=30)
    monkeypatch.setattr(run_figures, 'save', save)
    files = [tmp_path / 'fig3.png', tmp_path / 'fig4.png']
    assert run_figures.plot_figures_3_and_4(curves, labels, files) == files
    return figures, files


def test_a_bags_torques_are_drawn_held_at_their_own_stamps(run, monkeypatch, tmp_path):
    curves = run_figures.curves_of_run(run)
    # A bag's torque_cmd has stamps of its own: here every other state's.
    bag = dict(curves, torque_time=curves['time'][::2],
               rider_lean_torque=curves['rider_lean_torque'][::2],
               rear_wheel_torque=curves['rear_wheel_torque'][::2])
    labels = run_figures.of_bag('paper_bag')
    (fig3, fig4), files = _drawn(monkeypatch, bag, labels, tmp_path)
    for path in files:
        assert path.read_bytes()[:8] == PNG_MAGIC
    top, bottom = fig4.axes
    torques = [line for line in top.get_lines() if 'torque' in line.get_label()]
    assert len(torques) == 2
    for line in torques:
        assert line.get_drawstyle() == 'steps-post'
        np.testing.assert_array_equal(line.get_xdata(), bag['torque_time'])
    assert top.get_title() == labels.title_4 and fig3.axes[0].get_title() == labels.title_3
    angles = [line.get_label() for line in bottom.get_lines()][:3]
    assert angles == list(labels.angles)
    # No mark of a step: a bag does not say when its references stepped.
    assert all(len(set(line.get_xdata())) > 1 for ax in fig3.axes for line in ax.get_lines())


def test_a_simulated_run_marks_the_step_and_draws_its_torques_as_lines(run, monkeypatch,
                                                                       tmp_path):
    labels = run_figures.of_simulation(7.0, step_time=1.0)
    (fig3, fig4), _ = _drawn(monkeypatch, run_figures.curves_of_run(run), labels, tmp_path)
    for ax in fig3.axes:
        marks = [line for line in ax.get_lines() if list(line.get_xdata()) == [1.0, 1.0]]
        assert len(marks) == 1
    assert {line.get_drawstyle() for line in fig4.axes[0].get_lines()} == {'default'}
    assert fig3.axes[1].get_xlabel() == labels.time == 'time [s]'
