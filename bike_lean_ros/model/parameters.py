"""
Bicycle parameter sets: loading from YAML and validation.

Names follow Meijaard et al. 2007 for the wheels, the fork and the geometry; the rear frame
with the rider's legs is BF and the rider's upper body BR (Peterson & Hubbard 2008, Table 2),
with the rider lean hinge at height hR above the ground. Positions are in the x-z plane of the
upright bicycle, from the rear contact point (x forward, z down); inertias about each body's
own mass centre in the benchmark axes, in kg m^2, as matrix entries (IBFxz is the xz entry).
"""

import math
import pathlib

from bike_lean_ros.model._generated_eom import PARAMETER_NAMES
import numpy as np
import yaml

MASSES = ('mR', 'mBF', 'mBR', 'mH', 'mF')
LENGTHS_POSITIVE = ('w', 'rR', 'rF', 'hR')
# Each body's inertia matrix as (xx, yy, zz, xz) parameter names; None where zero by symmetry.
INERTIAS = {
    'R': ('IRxx', 'IRyy', 'IRxx', None),
    'BF': ('IBFxx', 'IBFyy', 'IBFzz', 'IBFxz'),
    'BR': ('IBRxx', 'IBRyy', 'IBRzz', 'IBRxz'),
    'H': ('IHxx', 'IHyy', 'IHzz', 'IHxz'),
    'F': ('IFxx', 'IFyy', 'IFxx', None),
}


class ParameterError(ValueError):
    """A parameter or configuration file that cannot be used; the message names file and key."""


def ros_parameters(data, path):
    """
    Return the parameter mapping of a YAML document, plain or in ROS params-file form.

    A ROS 2 params file nests the parameters as ``<node or /**>: {ros__parameters: {...}}``;
    the same file then serves both the command line and ``--ros-args --params-file``.
    """
    if not isinstance(data, dict):
        raise ParameterError(f'{path}: the file must hold a mapping of parameter names')
    if len(data) == 1:
        (node, inner), = data.items()
        if isinstance(inner, dict) and 'ros__parameters' in inner:
            if set(inner) != {'ros__parameters'} or not isinstance(
                    inner['ros__parameters'], dict):
                raise ParameterError(f'{path}: {node}: expected only a ros__parameters mapping')
            return inner['ros__parameters']
    return data


def read_yaml(path):
    """Parse a YAML file; unreadable or malformed files raise ParameterError naming it."""
    path = pathlib.Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise ParameterError(f'{path}: cannot read: {error.strerror}') from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ParameterError(f'{path}: not valid YAML: {error}') from None


def check_number(value, path, key):
    """Return value as a float, or raise ParameterError if it is not a finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f'{path}: {key}: expected a number, got {value!r}')
    if not math.isfinite(value):
        raise ParameterError(f'{path}: {key}: expected a finite number, got {value!r}')
    return float(value)


class BicycleParameters:
    """A validated parameter set of the bicycle with a leaning rider (SI units)."""

    def __init__(self, values, source='<parameters>'):
        self.source = str(source)
        self.values = self._validate(dict(values), self.source)
        self.as_tuple = tuple(self.values[name] for name in PARAMETER_NAMES)

    @classmethod
    def from_yaml(cls, path):
        """Load and validate a parameter file (plain or ROS params-file YAML)."""
        return cls(ros_parameters(read_yaml(path), path), source=path)

    def __getitem__(self, name):
        return self.values[name]

    def inertia_matrix(self, body):
        """Return the 3x3 inertia matrix of a body (R, BF, BR, H, F) about its mass centre."""
        xx, yy, zz, xz = (0.0 if n is None else self.values[n] for n in INERTIAS[body])
        return np.array([[xx, 0.0, xz], [0.0, yy, 0.0], [xz, 0.0, zz]])

    def combined_rear_body(self):
        """
        Mass, mass centre (x, z) and inertia of BF and BR together, rider lean zero.

        This is the benchmark's rigid rear body B when the split is consistent.
        """
        v = self.values
        mass = v['mBF'] + v['mBR']
        centre = np.array([v['mBF'] * v['xBF'] + v['mBR'] * v['xBR'],
                           v['mBF'] * v['zBF'] + v['mBR'] * v['zBR']]) / mass
        inertia = np.zeros((3, 3))
        for body, m, x, z in (('BF', v['mBF'], v['xBF'], v['zBF']),
                              ('BR', v['mBR'], v['xBR'], v['zBR'])):
            d = np.array([x - centre[0], 0.0, z - centre[1]])
            inertia += self.inertia_matrix(body) + m * (d @ d * np.eye(3) - np.outer(d, d))
        return mass, centre, inertia

    @staticmethod
    def _validate(values, path):
        missing = [k for k in PARAMETER_NAMES if k not in values]
        if missing:
            raise ParameterError(f'{path}: {missing[0]}: missing parameter'
                                 + (f' (also missing: {", ".join(missing[1:])})'
                                    if len(missing) > 1 else ''))
        unknown = sorted(str(k) for k in values if k not in PARAMETER_NAMES)
        if unknown:
            raise ParameterError(f'{path}: {unknown[0]}: unknown parameter (expected only '
                                 f'{", ".join(PARAMETER_NAMES)})')
        values = {k: check_number(values[k], path, k) for k in PARAMETER_NAMES}
        for key in MASSES + LENGTHS_POSITIVE + ('g',):
            if values[key] <= 0.0:
                raise ParameterError(f'{path}: {key}: must be positive, got {values[key]!r}')
        if not abs(values['lam']) < math.pi / 2:
            raise ParameterError(f'{path}: lam: the steer axis tilt must lie within '
                                 f'(-pi/2, pi/2) rad, got {values["lam"]!r}')
        for body, names in INERTIAS.items():
            xx, yy, zz, xz = (0.0 if n is None else values[n] for n in names)
            key = '/'.join(dict.fromkeys(n for n in names if n is not None))
            matrix = np.array([[xx, 0.0, xz], [0.0, yy, 0.0], [xz, 0.0, zz]])
            principal = np.linalg.eigvalsh(matrix)
            if principal[0] <= 0.0:
                raise ParameterError(
                    f'{path}: {key}: the inertia matrix of {body} is not positive definite '
                    f'(principal moments {", ".join(f"{m:.6g}" for m in principal)})')
            a, b, c = principal
            tolerance = 1e-12 * c
            if c > a + b + tolerance:
                raise ParameterError(
                    f'{path}: {key}: the inertia matrix of {body} breaks the triangle '
                    f'inequality ({c:.6g} > {a:.6g} + {b:.6g}): no real body has it')
        if not 0.0 < values['hR'] < -values['zBR']:
            raise ParameterError(
                f'{path}: hR: the rider lean hinge must lie between the ground and the '
                f"rider's mass centre (0 < hR < -zBR = {-values['zBR']!r}), got "
                f'{values["hR"]!r}')
        return values
