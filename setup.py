"""Packaging for bike_lean_ros (ament_python layout, installable with pip)."""

from glob import glob
import os
import runpy

from setuptools import find_packages
from setuptools import setup

package_name = 'bike_lean_ros'

_executables = runpy.run_path(os.path.join(package_name, 'executables.py'))
EXECUTABLES = _executables['EXECUTABLES']

# `pip install` ignores setup.cfg's install_scripts, but `ros2 run` wants an
# executable at <prefix>/lib/<package>/<name>: generate one sh trampoline per
# executable and install it as data, mode 0755 (the wheel keeps the mode).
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
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
        ('share/' + package_name + '/config/scenarios',
         sorted(glob('config/scenarios/*.yaml'))),
        ('lib/' + package_name, _trampolines),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='bike_lean_ros maintainers',
    maintainer_email='maintainers@bike-lean-ros.invalid',
    description='Bicycle with a leaning rider: plant, controller and reference nodes.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': ['bike-lean = bike_lean_ros.cli:main'] + [
            f'{name} = {target}' for name, target in sorted(EXECUTABLES.items())
        ],
    },
)
