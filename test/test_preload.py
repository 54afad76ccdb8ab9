"""The plant's kernels loaded in a thread beside the start (sim.Plant.preload), without ROS."""

from bike_lean_ros import sim
from bike_lean_ros.model import bicycle
from bike_lean_ros.model.bicycle import Bicycle
import numpy as np

DT = 0.005


def test_a_preload_leaves_the_plant_as_it_was_and_its_run_the_same_to_the_bit(parameters):
    start = {'lean': 0.05, 'rear_wheel_rate': -6.0 / parameters['rR']}
    plain = sim.Plant(Bicycle(parameters), sim.initial_state(Bicycle(parameters), start))
    model = Bicycle(parameters)
    preloaded = sim.Plant(model, sim.initial_state(model, start))
    guess = model._pitch_guess
    thread = preloaded.preload(DT)
    thread.join(120)
    assert not thread.is_alive()
    assert 'kernels' in bicycle._COMPILED and 'dop853' in bicycle._COMPILED
    assert model._pitch_guess == guess and preloaded.time == 0.0
    assert np.array_equal(preloaded.state, plain.state)
    for k in range(20):
        torques = (np.sin(k), 0.5)
        assert np.array_equal(preloaded.step(torques, DT), plain.step(torques, DT)), k


def test_a_model_that_is_not_compiled_has_nothing_to_preload(parameters):
    model = Bicycle(parameters, compiled=False)
    assert sim.Plant(model, model.upright_state(5.0)).preload(DT) is None
