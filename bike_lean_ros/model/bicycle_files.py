"""
BicycleParameters' file formats, read into the project's parameters (numpy-free).

Two formats of the field's data set (BicycleParameters, Moore et al.):

* `<Name>Benchmark.txt`: one `key = value` a line in Meijaard 2007's parameterization, the
  value written `1.121+/-0.002` (nominal and standard uncertainty) or plain; the rear frame
  B is one rigid body (a rider, if any, lumped into it).
* a parameter-set YAML (`parameterization:`, `rider:`, `values:`): `benchmark` (Meijaard
  2007, the same keys), `mooreriderlean2012` (Moore 2012's Whipple bicycle with a leaning
  upper body, the keys of BicycleParameters' `MooreRiderLean2012ParameterSet`) or
  `principal` (Moore and Hubbard 2019, `Moore2019ParameterSet`: a rigid rider P).

Each is turned into the values of `parameters.PARAMETER_NAMES` (the split rear body BF + BR
of Peterson & Hubbard 2008). A Whipple bicycle (one rear body B) becomes BF = B and an
upper body BR of no mass and no inertia: with the rider lean locked (`rigid_rider`), the
model is then exactly the Whipple bicycle. Moore's set maps body for body: C (the rear frame
with the rider's legs) to BF, G (the upper body) to BR, D, E, F to R, H, F; its hinge lies
straight above the rear wheel centre, d4 below it, about a horizontal axis in the frame
plane, which is the project's hinge at hR = rr - d4.
"""

import math
import re

from bike_lean_ros.core.errors import quote, quote_text
from bike_lean_ros.model.parameters import check_number, ParameterError, parse_yaml, \
    read_text

# Meijaard 2007's parameters of a Whipple bicycle (BicycleParameters' Benchmark.txt keys).
BENCHMARK_KEYS = ('w', 'c', 'lam', 'g', 'rR', 'mR', 'IRxx', 'IRyy', 'xB', 'zB', 'mB', 'IBxx',
                  'IByy', 'IBzz', 'IBxz', 'xH', 'zH', 'mH', 'IHxx', 'IHyy', 'IHzz', 'IHxz',
                  'rF', 'mF', 'IFxx', 'IFyy')
# Keys some of BicycleParameters' files carry beyond the benchmark's (lateral offsets that
# are zero, the wheels' third moments, the Rigid bicycle's parts G and S already summed in
# B): read, shown, not simulated.
BENCHMARK_EXTRA_KEYS = frozenset(
    ('yB', 'yH', 'IRzz', 'IFzz', 'v')
    + tuple(f'{q}{body}' for body in 'GS' for q in ('m', 'x', 'y', 'z'))
    + tuple(f'I{body}{axes}' for body in 'GS' for axes in ('xx', 'yy', 'zz', 'xz')))
# Moore 2012's leaning-rider parameters (MooreRiderLean2012ParameterSet), v excepted.
MOORE_RIDER_LEAN_KEYS = ('c9', 'd1', 'd2', 'd3', 'd4', 'g', 'ic11', 'ic22', 'ic31', 'ic33',
                         'id11', 'id22', 'ie11', 'ie22', 'ie31', 'ie33', 'if11', 'if22',
                         'ig11', 'ig22', 'ig31', 'ig33', 'k9', 'l1', 'l2', 'l3', 'l4', 'l5',
                         'l6', 'mc', 'md', 'me', 'mf', 'mg', 'rf', 'rr')
# Moore and Hubbard 2019's principal parameters (Moore2019ParameterSet; a rigid rider P).
PRINCIPAL_KEYS = ('alphaD', 'alphaH', 'alphaP', 'c', 'g', 'kDaa', 'kDbb', 'kDyy', 'kFaa',
                  'kFyy', 'kHaa', 'kHbb', 'kHyy', 'kPaa', 'kPbb', 'kPyy', 'kRaa', 'kRyy', 'lP',
                  'lam', 'mD', 'mF', 'mH', 'mP', 'mR', 'rF', 'rR', 'w', 'wP', 'xD', 'xH', 'xP',
                  'zD', 'zH', 'zP')
PRINCIPAL_EXTRA_KEYS = frozenset(('v', 'alphaF', 'alphaR', 'kFbb', 'kRbb', 'yD', 'yF', 'yH',
                                  'yP', 'yR', 'zR', 'zF', 'xR', 'xF'))
PARAMETERIZATIONS = ('benchmark', 'mooreriderlean2012', 'principal')
_NUMBER = r'[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:nan|inf)'
_LINE = re.compile(rf'^\s*(\w+)\s*=\s*({_NUMBER})\s*(?:\+/-\s*({_NUMBER}))?\s*$',
                   re.IGNORECASE)


class Measured:
    """Nominal values and their standard uncertainties of one file, by the file's keys."""

    def __init__(self, nominal, uncertainty, parameterization):
        self.nominal = nominal
        self.uncertainty = uncertainty
        self.parameterization = parameterization


def read_benchmark_text(path):
    """Read a `<Name>Benchmark.txt`; ParameterError names the file, line and key."""
    nominal, uncertainty = {}, {}
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith('#'):
            continue
        match = _LINE.match(line)
        if match is None:
            raise ParameterError(f'{path}: line {number}: expected `key = value` or `key = '
                                 f'value+/-uncertainty`, got {quote_text(line.strip(), 80)}')
        key, value, spread = match.groups()
        if key in nominal:
            raise ParameterError(f'{path}: {key}: duplicate key (line {number})')
        nominal[key] = check_number(float(value), path, key)
        uncertainty[key] = (0.0 if spread is None
                            else check_number(float(spread), path, f'{key} uncertainty'))
    _check_keys(nominal, BENCHMARK_KEYS, BENCHMARK_EXTRA_KEYS, path, 'benchmark')
    return Measured(nominal, uncertainty, 'benchmark')


def read_parameter_set(path):
    """Read a BicycleParameters parameter-set YAML (`parameterization:`, `values:`)."""
    data = parse_yaml(read_text(path), path)
    if not isinstance(data, dict) or 'values' not in data:
        raise ParameterError(f'{path}: values: missing (a parameter set holds '
                             'parameterization:, rider: and values:)')
    kind = data.get('parameterization')
    if not isinstance(kind, str) or kind.lower() not in PARAMETERIZATIONS:
        raise ParameterError(f'{path}: parameterization: unknown {quote(kind, 80)} (known: '
                             f'{", ".join(PARAMETERIZATIONS)})')
    kind = kind.lower()
    values = data['values']
    if not isinstance(values, dict):
        raise ParameterError(f'{path}: values: expected a mapping of parameter names')
    nominal = {str(k): check_number(v, path, f'values: {quote_text(k, 80)}')
               for k, v in values.items()}
    if kind == 'benchmark':
        _check_keys(nominal, BENCHMARK_KEYS, BENCHMARK_EXTRA_KEYS, path, kind)
    elif kind == 'principal':
        _check_keys(nominal, PRINCIPAL_KEYS, PRINCIPAL_EXTRA_KEYS, path, kind)
    else:
        _check_keys(nominal, MOORE_RIDER_LEAN_KEYS, {'v'}, path, kind)
    return Measured(nominal, {k: 0.0 for k in nominal}, kind)


def _check_keys(values, required, extra, path, kind):
    missing = [k for k in required if k not in values]
    if missing:
        raise ParameterError(f'{path}: {missing[0]}: missing parameter of the {kind} '
                             'parameterization' + (f' (also missing: {", ".join(missing[1:])})'
                                                   if len(missing) > 1 else ''))
    unknown = sorted(k for k in values if k not in required and k not in extra)
    if unknown:
        raise ParameterError(f'{path}: {quote_text(unknown[0], 80)}: unknown parameter of the '
                             f'{kind} parameterization (expected {", ".join(required)})')


def whipple_values(b):
    """
    Return the project's values of a Whipple bicycle (Meijaard 2007 keys): BF = B, BR massless.

    The massless upper body sits at the rear axle's height, its hinge halfway down: it
    carries nothing and matters to nothing, and the model that locks it is the Whipple's.
    """
    values = {k: b[k] for k in ('w', 'c', 'lam', 'g', 'rR', 'mR', 'IRxx', 'IRyy', 'xH', 'zH',
                                'mH', 'IHxx', 'IHyy', 'IHzz', 'IHxz', 'rF', 'mF', 'IFxx',
                                'IFyy')}
    values.update({'mBF': b['mB'], 'xBF': b['xB'], 'zBF': b['zB'], 'IBFxx': b['IBxx'],
                   'IBFyy': b['IByy'], 'IBFzz': b['IBzz'], 'IBFxz': b['IBxz'],
                   'mBR': 0.0, 'xBR': 0.0, 'zBR': -b['rR'], 'IBRxx': 0.0, 'IBRyy': 0.0,
                   'IBRzz': 0.0, 'IBRxz': 0.0, 'hR': b['rR'] / 2})
    return values


def _principal_body(p, body):
    """Mass, centre and (xx, yy, zz, xz) inertia of a body of Moore 2019's principal set."""
    mass, angle = p[f'm{body}'], p[f'alpha{body}']
    first, second = mass * p[f'k{body}aa'] ** 2, mass * p[f'k{body}bb'] ** 2
    c, s = math.cos(angle), math.sin(angle)
    return {'mass': mass, 'x': p[f'x{body}'], 'z': p[f'z{body}'],
            'Ixx': c * c * first + s * s * second, 'Iyy': mass * p[f'k{body}yy'] ** 2,
            'Izz': s * s * first + c * c * second, 'Ixz': -c * s * (first - second)}


def principal_values(p):
    """
    Return the project's values of a principal set (Moore 2019): a Whipple bicycle.

    Its rider P is one rigid body: with the rear frame D it is the rear body B (as
    BicycleParameters converts it to Meijaard 2007's), and no upper body leans.
    """
    mass, x, z, (xx, yy, zz, xz) = _parallel_axes([_principal_body(p, 'D'),
                                                   _principal_body(p, 'P')])
    fork = _principal_body(p, 'H')
    b = {'w': p['w'], 'c': p['c'], 'lam': p['lam'], 'g': p['g'], 'rR': p['rR'],
         'mR': p['mR'], 'IRxx': p['mR'] * p['kRaa'] ** 2, 'IRyy': p['mR'] * p['kRyy'] ** 2,
         'mB': mass, 'xB': x, 'zB': z, 'IBxx': xx, 'IByy': yy, 'IBzz': zz, 'IBxz': xz,
         'mH': p['mH'], 'xH': p['xH'], 'zH': p['zH'], 'IHxx': fork['Ixx'],
         'IHyy': fork['Iyy'], 'IHzz': fork['Izz'], 'IHxz': fork['Ixz'], 'rF': p['rF'],
         'mF': p['mF'], 'IFxx': p['mF'] * p['kFaa'] ** 2, 'IFyy': p['mF'] * p['kFyy'] ** 2}
    return whipple_values(b)


def _steer_axis_tilt(m, path):
    """Moore's nominal pitch (the steer axis tilt) from d1, d2, d3 and the wheel radii."""
    radius = math.hypot(m['d1'] + m['d3'], m['d2'])
    sine = (m['rf'] - m['rr']) / radius if radius > 0 else math.inf
    if not abs(sine) <= 1.0:
        raise ParameterError(f'{path}: d1/d2/d3: the geometry has no upright configuration '
                             '(the front wheel cannot touch the ground)')
    return math.atan2(m['d2'], m['d1'] + m['d3']) + math.asin(sine)


def _level(tilt, i11, i22, i33, i31):
    """(xx, yy, zz, xz) of an inertia given in axes pitched by `tilt` (c1, c2, c3)."""
    c, s = math.cos(tilt), math.sin(tilt)
    xx = c * c * i11 + 2 * c * s * i31 + s * s * i33
    zz = s * s * i11 - 2 * c * s * i31 + c * c * i33
    xz = -c * s * i11 + (c * c - s * s) * i31 + c * s * i33
    return xx, i22, zz, xz


def moore_rider_lean_values(m, path):
    """
    Return the project's values of a MooreRiderLean2012 set, and its k9 and c9.

    Moore's rear frame C and fork E are pitched by the steer axis tilt lam (c3 along the
    steer axis); the upper body G is level (dircos body212 -lam, then the lean q9 about g1).
    """
    lam = _steer_axis_tilt(m, path)
    c, s = math.cos(lam), math.sin(lam)
    trail = m['rf'] * math.tan(lam) - m['d3'] / c
    wheelbase = m['d1'] / c - trail + m['rr'] * math.tan(lam)
    hinge = m['rr'] - m['d4']
    values = {
        'w': wheelbase, 'c': trail, 'lam': lam, 'g': m['g'],
        'rR': m['rr'], 'mR': m['md'], 'IRxx': m['id11'], 'IRyy': m['id22'],
        'mBF': m['mc'], 'xBF': m['l1'] * c + m['l2'] * s,
        'zBF': -m['rr'] - m['l1'] * s + m['l2'] * c,
        'mBR': m['mg'], 'xBR': m['l5'], 'zBR': m['l6'] - hinge, 'hR': hinge,
        'IBRxx': m['ig11'], 'IBRyy': m['ig22'], 'IBRzz': m['ig33'], 'IBRxz': m['ig31'],
        'xH': wheelbase + m['l3'] * c + m['l4'] * s,
        'zH': -m['rf'] - m['l3'] * s + m['l4'] * c, 'mH': m['me'],
        'rF': m['rf'], 'mF': m['mf'], 'IFxx': m['if11'], 'IFyy': m['if22'],
    }
    for body, key in (('BF', 'ic'), ('H', 'ie')):
        xx, yy, zz, xz = _level(lam, m[f'{key}11'], m[f'{key}22'], m[f'{key}33'],
                                m[f'{key}31'])
        values.update({f'I{body}xx': xx, f'I{body}yy': yy, f'I{body}zz': zz,
                       f'I{body}xz': xz})
    return values, {'k9': m['k9'], 'c9': m['c9']}


def _parallel_axes(bodies):
    """Mass, mass centre (x, z) and (xx, yy, zz, xz) inertia of bodies taken together."""
    mass = sum(b['mass'] for b in bodies)
    x = sum(b['mass'] * b['x'] for b in bodies) / mass
    z = sum(b['mass'] * b['z'] for b in bodies) / mass
    xx = sum(b['Ixx'] + b['mass'] * (b['z'] - z) ** 2 for b in bodies)
    yy = sum(b['Iyy'] + b['mass'] * ((b['x'] - x) ** 2 + (b['z'] - z) ** 2) for b in bodies)
    zz = sum(b['Izz'] + b['mass'] * (b['x'] - x) ** 2 for b in bodies)
    xz = sum(b['Ixz'] - b['mass'] * (b['x'] - x) * (b['z'] - z) for b in bodies)
    return mass, x, z, (xx, yy, zz, xz)


def with_rider(b, seated):
    """
    Return the project's values of a Whipple bicycle `b` with a seated rider's two bodies.

    `seated` is one bicycle's entry of data/riders/<rider>.yaml (codegen/riders.py): the
    lower body joins the rear frame B as BF, the upper body is BR, leaning about the hinge
    at `hinge_height` (hR).
    """
    values = whipple_values(b)
    frame = {'mass': b['mB'], 'x': b['xB'], 'z': b['zB'], 'Ixx': b['IBxx'], 'Iyy': b['IByy'],
             'Izz': b['IBzz'], 'Ixz': b['IBxz']}
    mass, x, z, inertia = _parallel_axes([frame, seated['lower']])
    values.update({'mBF': mass, 'xBF': x, 'zBF': z})
    values.update(zip(('IBFxx', 'IBFyy', 'IBFzz', 'IBFxz'), inertia))
    upper = seated['upper']
    values.update({'mBR': upper['mass'], 'xBR': upper['x'], 'zBR': upper['z'],
                   'IBRxx': upper['Ixx'], 'IBRyy': upper['Iyy'], 'IBRzz': upper['Izz'],
                   'IBRxz': upper['Ixz'], 'hR': seated['hinge_height']})
    return values
