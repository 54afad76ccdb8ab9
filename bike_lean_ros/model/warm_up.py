"""
Compile the plant's numba kernels (or load them from numba's cache): `python -m` this.

`scripts/_env.sh` runs it after installing the package, so that the nodes start without
compiling; the benchmark runs it to time a warm start.
"""

import time

from bike_lean_ros.core import paths
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
import numpy as np


def warm_up():
    """
    Compile every kernel with the types Bicycle passes; return the seconds it took.

    About 10 s on a cold cache, well under 1 s on a warm one.
    """
    start = time.perf_counter()
    model = Bicycle(BicycleParameters.from_yaml(paths.config_file('bicycle.yaml')))
    state = model.upright_state(5.0)
    model.state_derivative(state, (0.0, 0.0))
    model.rates(state)
    model.outputs(state)
    step = model.integrate(state, (0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 1.0, 1.0)
    model.integrate(step.state, (0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 1.0, 1.0,
                    (step.end_slope, step.end_input, np.zeros(2)))
    model.integrate(step.state, (0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 0.0, 0.0)  # a fall
    # The same kernels with the steer torque (a third input: same argument types).
    model.integrate(step.state, (0.0, 0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 1.0, 1.0)
    return time.perf_counter() - start


if __name__ == '__main__':
    import numba

    from bike_lean_ros.model import kernels
    print(f'bike_lean_ros: compiled kernels ready in {warm_up():.1f} s '
          f'(cache: {numba.config.CACHE_DIR or "beside " + kernels.__file__})')
