"""
Bicycle parameter sets: loading from YAML and validation.

Names follow Meijaard et al. 2007 for the wheels, the fork and the geometry; the rear frame
with the rider's legs is BF and the rider's upper body BR (Peterson & Hubbard 2008, Table 2),
with the rider lean hinge at height hR above the ground. Positions are in the x-z plane of the
upright bicycle, from the rear contact point (x forward, z down); inertias about each body's
own mass centre in the benchmark axes, in kg m^2, as matrix entries (IBFxz is the xz entry).
"""

import math
import os
import pathlib
import re
import stat

from bike_lean_ros.core.errors import BadInput, quote, quote_text
from bike_lean_ros.model._generated_eom import PARAMETER_NAMES
import yaml

MASSES = ('mR', 'mBF', 'mBR', 'mH', 'mF')
# Bounds of every parameter (SI units): far outside any bicycle, inside what the numerics
# of the model take (a mass of 1e-300 kg or 1e300 kg makes its matrices singular).
PARAMETER_BOUND = 1e4            # |value| of every parameter [kg, m, kg m^2, rad, m/s^2]
SMALLEST_POSITIVE = 1e-3         # masses [kg], w, rR, rF, hR [m], g [m/s^2]
MAX_FILE_BYTES = 1 << 20         # a configuration file is read up to 1 MiB
MAX_YAML_DEPTH = 50              # nesting of mappings and sequences
MAX_YAML_NODES = 100_000         # nodes of a document with its aliases expanded
LENGTHS_POSITIVE = ('w', 'rR', 'rF', 'hR')
# The rider hinge's passive spring [N m/rad] and damper [N m s/rad] (Moore 2012's k9, c9):
# not negative, and 0 when a file does not give them (then the hinge is free, as the paper's).
PASSIVE_HINGE = {'k9': 0.0, 'c9': 0.0}
PASSIVE_HINGE_DESCRIPTIONS = {
    'k9': "the rider hinge's passive spring [N m/rad] (Moore 2012's k9; 0: a free hinge)",
    'c9': "the rider hinge's passive damper [N m s/rad] (Moore 2012's c9; 0: none)",
}
# Each body's inertia matrix as (xx, yy, zz, xz) parameter names; None where zero by symmetry.
INERTIAS = {
    'R': ('IRxx', 'IRyy', 'IRxx', None),
    'BF': ('IBFxx', 'IBFyy', 'IBFzz', 'IBFxz'),
    'BR': ('IBRxx', 'IBRyy', 'IBRzz', 'IBRxz'),
    'H': ('IHxx', 'IHyy', 'IHzz', 'IHxz'),
    'F': ('IFxx', 'IFyy', 'IFxx', None),
}


def bounds(name):
    """
    Return (low, high), the closed interval a parameter must lie in on its own (SI units).

    What else `BicycleParameters` requires (positive definite inertias, the triangle
    inequality, lam strictly inside (-pi/2, pi/2), the rider's mass centre above the hinge)
    takes more than one number or an open bound and is checked there.
    """
    if name in MASSES + LENGTHS_POSITIVE + ('g',):
        return SMALLEST_POSITIVE, PARAMETER_BOUND
    if name == 'lam':
        return -math.pi / 2, math.pi / 2
    if name in PASSIVE_HINGE:
        return 0.0, PARAMETER_BOUND
    return -PARAMETER_BOUND, PARAMETER_BOUND


class ParameterError(BadInput):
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
                raise ParameterError(f'{path}: {quote_text(node, 80)}: expected only a '
                                     'ros__parameters mapping')
            return inner['ros__parameters']
    return data


class _YamlLimit(Exception):
    """A YAML document past a limit (nesting, expanded size, a duplicate key)."""


class _Loader(yaml.SafeLoader):
    """
    SafeLoader that refuses duplicate keys and deep nesting, and reads 1e6 as a number.

    PyYAML (YAML 1.1) resolves `1e6` and `2.5e3` (an exponent without a sign or without a
    dot) as strings; YAML 1.2 and every other tool read them as floats, and so do we.
    """

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise _YamlLimit(f'nested deeper than {MAX_YAML_DEPTH} levels')
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == 'tag:yaml.org,2002:merge':
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                except TypeError:
                    raise _YamlLimit(f'{quote(key)}: a key that is not a scalar (line '
                                     f'{key_node.start_mark.line + 1})') from None
                if duplicate:
                    shown = quote_text(key, 80) if isinstance(key, str) else quote(key, 80)
                    raise _YamlLimit(f'{shown}: duplicate key (line '
                                     f'{key_node.start_mark.line + 1})')
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$'),
    list('-+.0123456789'))


def _expanded_size(node):
    """Nodes of a composed document with every alias expanded (memoized: linear time)."""
    memo, open_nodes = {}, set()

    def size(node, depth):
        if depth > MAX_YAML_DEPTH:
            raise _YamlLimit(f'nested deeper than {MAX_YAML_DEPTH} levels (through aliases)')
        key = id(node)
        if key in memo:
            return memo[key]
        if key in open_nodes:
            raise _YamlLimit('a recursive alias (a node that contains itself)')
        open_nodes.add(key)
        total = 1
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        else:
            children = ()
        for child in children:
            total += size(child, depth + 1)
            if total > MAX_YAML_NODES:
                raise _YamlLimit(f'expands to more than {MAX_YAML_NODES} nodes (an alias '
                                 'bomb?)')
        open_nodes.discard(key)
        memo[key] = total
        return total
    return size(node, 1)


def read_text(path, limit=MAX_FILE_BYTES, kind='YAML text'):
    """
    Return the text of a UTF-8 file; ParameterError names it and says what is wrong.

    The one reader of the package's text files (YAML, JSON, CSV). Reads at most `limit`
    bytes (MAX_FILE_BYTES, a configuration file's; a device such as /dev/zero or
    /dev/urandom costs one bounded read, never a hang); refuses directories, FIFOs and
    sockets, binary files (a NUL byte) and text that is not UTF-8. `kind` names what the
    file should have been.
    """
    path = pathlib.Path(path)
    try:
        info = os.stat(path)
    except OSError as error:
        raise ParameterError(f'{path}: cannot read: {error.strerror}') from None
    except ValueError as error:     # a NUL character in the name
        raise ParameterError(f'{quote(str(path))}: cannot read: {error}') from None
    if stat.S_ISDIR(info.st_mode):
        raise ParameterError(f'{path}: cannot read: is a directory, not a file')
    if stat.S_ISFIFO(info.st_mode) or stat.S_ISSOCK(info.st_mode):
        raise ParameterError(f'{path}: cannot read: a FIFO or socket, not a regular file')
    too_large = f'larger than {limit // (1 << 20)} MiB, the limit of ' + (
        'a configuration file' if limit == MAX_FILE_BYTES else f'its {kind}')
    if stat.S_ISREG(info.st_mode) and info.st_size > limit:
        raise ParameterError(f'{path}: {too_large} ({info.st_size} bytes)')
    chunks, size = [], 0
    try:
        # O_NONBLOCK: a terminal or other device without data fails at once, never waits.
        fd = os.open(path, os.O_RDONLY | getattr(os, 'O_NONBLOCK', 0))
        with os.fdopen(fd, 'rb', buffering=0) as f:
            while size <= limit:
                chunk = f.read(limit + 1 - size)
                if not chunk:
                    break
                chunks.append(chunk)
                size += len(chunk)
    except OSError as error:
        raise ParameterError(f'{path}: cannot read: {error.strerror or error}') from None
    data = b''.join(chunks)
    if len(data) > limit:
        raise ParameterError(f'{path}: {too_large}')
    nul = data.find(b'\0')
    if nul >= 0:
        raise ParameterError(f'{path}: a binary file (NUL byte at offset {nul}), not {kind}')
    try:
        return data.decode('utf-8-sig')
    except UnicodeDecodeError as error:
        raise ParameterError(f'{path}: not UTF-8 text (byte 0x{data[error.start]:02x} at '
                             f'offset {error.start})') from None


def _yaml_problem(error):
    """One line of a PyYAML error: the problem and where (line, column)."""
    problem = ' '.join(str(p) for p in (getattr(error, 'context', None),
                                        getattr(error, 'problem', None)) if p)
    mark = getattr(error, 'problem_mark', None) or getattr(error, 'context_mark', None)
    text = ' '.join(str(problem or error).split())
    if mark is not None:
        text += f' (line {mark.line + 1}, column {mark.column + 1})'
    return quote_text(text)


def parse_yaml(text, path):
    """Parse YAML text with the limits of `_Loader`; ParameterError names the file."""
    loader = None
    try:
        loader = _Loader(text)
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node)
        return loader.construct_document(node)
    except _YamlLimit as error:
        raise ParameterError(f'{path}: {error}') from None
    except yaml.YAMLError as error:
        raise ParameterError(f'{path}: not valid YAML: {_yaml_problem(error)}') from None
    except (ValueError, OverflowError, RecursionError) as error:
        # int('1' * 5000) (past Python's 4300 digits), a timestamp such as 2001-13-45
        raise ParameterError(f'{path}: not valid YAML: a value that cannot be read '
                             f'({quote_text(" ".join(str(error).split()))})') from None
    finally:
        if loader is not None:
            loader.dispose()


def read_json(path, limit=MAX_FILE_BYTES):
    """Parse a JSON file; unreadable or malformed files raise ParameterError naming it."""
    import json
    text = read_text(path, limit, 'JSON text')
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as error:     # JSONDecodeError is a ValueError
        raise ParameterError(f'{path}: not valid JSON: '
                             f'{quote_text(" ".join(str(error).split()))}') from None


def read_yaml(path):
    """Parse a YAML file; unreadable or malformed files raise ParameterError naming it."""
    return parse_yaml(read_text(path), pathlib.Path(path))


def check_number(value, path, key):
    """Return value as a float, or raise ParameterError if it is not a finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f'{path}: {key}: expected a number, got {quote(value)}')
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise ParameterError(f'{path}: {key}: expected a finite number, got {quote(value)}')
    return number


def check_range(value, path, key, low, high, unit='', low_open=False):
    """
    Return value as a float in [low, high] ((low, high] with `low_open`), else raise.

    The error states the bound, e.g. 'rate: must be in [1, 10000] Hz, got 1e+06'.
    """
    number = check_number(value, path, key)
    if not ((low < number if low_open else low <= number) and number <= high):
        bracket = '(' if low_open else '['
        raise ParameterError(f'{path}: {key}: must be in {bracket}{low:g}, {high:g}]'
                             f'{" " + unit if unit else ""}, got {number:g}')
    return number


def principal_moments(xx, yy, zz, xz):
    """
    Eigenvalues, ascending, of [[xx, 0, xz], [0, yy, 0], [xz, 0, zz]] (no numpy needed).

    yy is one; the x-z block gives the other two in closed form.
    """
    mean, half = 0.5 * (xx + zz), 0.5 * (xx - zz)
    radius = math.hypot(half, xz)
    return sorted((mean - radius, yy, mean + radius))


class BicycleParameters:
    """A validated parameter set of the bicycle with a leaning rider (SI units)."""

    def __init__(self, values, source='<parameters>', measured=False):
        self.source = str(source)
        self.values = self._validate(dict(values), self.source, measured)
        self.as_tuple = tuple(self.values[name] for name in PARAMETER_NAMES)

    @property
    def has_rider(self):
        """Whether the upper body BR has mass (a Whipple bicycle's has none: lock it)."""
        return self.values['mBR'] > 0.0

    @classmethod
    def from_yaml(cls, path):
        """Load and validate a parameter file (plain or ROS params-file YAML)."""
        return cls(ros_parameters(read_yaml(path), path), source=path)

    def __getitem__(self, name):
        return self.values[name]

    def inertia_matrix(self, body):
        """Return the 3x3 inertia matrix of a body (R, BF, BR, H, F) about its mass centre."""
        import numpy as np
        xx, yy, zz, xz = (0.0 if n is None else self.values[n] for n in INERTIAS[body])
        return np.array([[xx, 0.0, xz], [0.0, yy, 0.0], [xz, 0.0, zz]])

    def combined_rear_body(self):
        """
        Mass, mass centre (x, z) and inertia of BF and BR together, rider lean zero.

        This is the benchmark's rigid rear body B when the split is consistent.
        """
        import numpy as np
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
    def _validate(values, path, measured=False):
        values = {**PASSIVE_HINGE, **values}
        missing = [k for k in PARAMETER_NAMES if k not in values]
        if missing:
            raise ParameterError(f'{path}: {missing[0]}: missing parameter'
                                 + (f' (also missing: {", ".join(missing[1:])})'
                                    if len(missing) > 1 else ''))
        unknown = sorted(str(k) for k in values if k not in PARAMETER_NAMES)
        if unknown:
            raise ParameterError(f'{path}: {quote_text(unknown[0], 80)}: unknown parameter '
                                 f'(expected only {", ".join(PARAMETER_NAMES)})')
        values = {k: check_number(values[k], path, k) for k in PARAMETER_NAMES}
        # `measured`: a bicycle of the field's data set (model/catalog.py). A Whipple
        # bicycle's upper body has no mass and no inertia (model/bicycle_files.py), and
        # measured inertias may break the triangle inequality by their measurement errors
        # (the Browser's frame does), which the equations do not need.
        no_rider = measured and all(values[k] == 0.0 for k in ('mBR',) + INERTIAS['BR'])
        for key in MASSES + LENGTHS_POSITIVE + ('g',):
            if no_rider and key == 'mBR':
                continue
            if values[key] <= 0.0:
                raise ParameterError(f'{path}: {key}: must be positive, got {values[key]!r}')
            if values[key] < SMALLEST_POSITIVE:
                raise ParameterError(f'{path}: {key}: must be at least {SMALLEST_POSITIVE:g} '
                                     f'(SI units), got {values[key]!r}')
        for key in PARAMETER_NAMES:
            if abs(values[key]) > PARAMETER_BOUND:
                raise ParameterError(f'{path}: {key}: must be within +-{PARAMETER_BOUND:g} '
                                     f'(SI units), got {values[key]!r}')
        for key in PASSIVE_HINGE:
            if values[key] < 0.0:
                raise ParameterError(f'{path}: {key}: must not be negative (a passive spring '
                                     f'or damper), got {values[key]!r}')
        if not abs(values['lam']) < math.pi / 2:
            raise ParameterError(f'{path}: lam: the steer axis tilt must lie within '
                                 f'(-pi/2, pi/2) rad, got {values["lam"]!r}')
        for body, names in INERTIAS.items():
            if no_rider and body == 'BR':
                continue
            xx, yy, zz, xz = (0.0 if n is None else values[n] for n in names)
            key = '/'.join(dict.fromkeys(n for n in names if n is not None))
            principal = principal_moments(xx, yy, zz, xz)
            if principal[0] <= 0.0:
                raise ParameterError(
                    f'{path}: {key}: the inertia matrix of {body} is not positive definite '
                    f'(principal moments {", ".join(f"{m:.6g}" for m in principal)})')
            a, b, c = principal
            tolerance = 1e-12 * c
            if c > a + b + tolerance and not measured:
                raise ParameterError(
                    f'{path}: {key}: the inertia matrix of {body} breaks the triangle '
                    f'inequality ({c:.6g} > {a:.6g} + {b:.6g}): no real body has it')
        if not 0.0 < values['hR'] < -values['zBR']:
            raise ParameterError(
                f'{path}: hR: the rider lean hinge must lie between the ground and the '
                f"rider's mass centre (0 < hR < -zBR = {-values['zBR']!r}), got "
                f'{values["hR"]!r}')
        return values
