"""Packaging for bike_lean_ros (ament_python layout, installable with pip)."""

from glob import glob
import os
import runpy

from setuptools import find_packages
from setuptools import setup

package_name = 'bike_lean_ros'

_executables = runpy.run_path(os.path.join(package_name, 'ros', 'executables.py'))
EXECUTABLES = _executables['EXECUTABLES']
CONSOLE_SCRIPTS = _executables['CONSOLE_SCRIPTS']

# `ros2 run` wants an executable at <prefix>/lib/<package>/<name>. Console
# scripts go to <prefix>/bin (pip ignores setup.cfg's install_scripts; setup.cfg
# sets none, so that `colcon build` puts them there too): generate one sh
# trampoline per node executable instead and install it as data, mode 0755
# (the wheel keeps the mode), the same way for pip and colcon.
_trampoline_dir = os.path.join('build', package_name + '_trampolines')
os.makedirs(_trampoline_dir, exist_ok=True)
_trampolines = []
for _name, _target in sorted(EXECUTABLES.items()):
    _path = os.path.join(_trampoline_dir, _name)
    with open(_path, 'w', encoding='utf-8') as f:
        f.write(_executables['trampoline'](_name, _target))
    os.chmod(_path, 0o755)
    _trampolines.append(_path)

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # The Fast DDS profile of the graph's processes (ros/runtime.py: dds_profile).
    package_data={package_name + '.ros': ['fastdds_profile.xml'],
                  # The bicycles and riders of model/catalog.py (data/SOURCES.md).
                  package_name: ['data/*.md', 'data/*.txt', 'data/bicycles/*.txt',
                                 'data/parameter_sets/*.yml', 'data/riders/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config',
         sorted(glob('config/*.yaml'))),
        ('share/' + package_name + '/config/scenarios',
         sorted(glob('config/scenarios/*.yaml'))),
        ('share/' + package_name + '/config/paths', sorted(glob('config/paths/*.yaml'))),
        ('share/' + package_name + '/config/sweeps', sorted(glob('config/sweeps/*.yaml'))),
        ('share/' + package_name + '/config/fleets', sorted(glob('config/fleets/*.yaml'))),
        ('lib/' + package_name, _trampolines),
    ],
    # The Python libraries the package imports (tested versions: requirements.txt). The ROS 2
    # packages (rclpy, ament_index_python, the message packages) are in package.xml only:
    # they come from a ROS installation or from their own wheels, under other names.
    install_requires=[
        'control',
        'dask',
        'distributed',
        'matplotlib',
        'numba',
        'numpy',
        'psutil',
        'PyYAML',
        'rosbags',
        'scipy',
        'sympy',
        'tqdm',
    ],
    zip_safe=True,
    maintainer='bike_lean_ros maintainers',
    maintainer_email='maintainers@bike-lean-ros.invalid',
    description='Bicycle with a leaning rider: plant, controller and reference nodes.',
    license='Apache-2.0',
    # The live view (bringup --view, bike-lean view): tested with requirements-view.txt's pin;
    # the view code follows the Rerun 0.41 API.
    # codegen/riders.py seats the riders again with BicycleParameters and yeadon (`.[riders]`;
    # nothing at run time imports them). The learning environments (bike_lean_ros.envs) need
    # gymnasium; the training example (examples/train_residual_policy.py) stable-baselines3
    # (which brings torch).
    extras_require={'test': ['pytest'], 'view': ['rerun-sdk>=0.41,<0.42'],
                    'riders': ['BicycleParameters', 'yeadon'],
                    'rl': ['gymnasium>=1.0,<2', 'stable-baselines3>=2.3']},
    entry_points={
        'console_scripts': [
            f'{name} = {target}' for name, target in sorted(CONSOLE_SCRIPTS.items())
        ],
    },
)
