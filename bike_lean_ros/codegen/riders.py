"""
Seat yeadon's riders on BicycleParameters' bicycles and write their two bodies as data.

The rider (yeadon's human inertia model, from the measurements of
`bike_lean_ros/data/raw/riders/<Rider>/RawData/`) is seated on each bicycle as
BicycleParameters does it (`bicycleparameters.rider.rider_on_bike`: the feet on the
pedals, the hands on the handlebar, from the bicycle's raw measurements in
`data/raw/bicycles/<Name>/RawData/`), and split in two at the hip joints, as Moore 2012's
leaning rider is:

* the lower body, the thighs and the shanks with the feet (yeadon's J1, J2, K1, K2): fixed
  to the rear frame, as the legs of a rider who pedals are, to first order;
* the upper body, the pelvis, thorax, chest and head and both arms (P, T, C, A1, A2, B1,
  B2): it leans about the line through the hip joints, the origin of yeadon's pelvis P,
  which is horizontal and in the frame plane when upright: the project's hinge, at height
  hR. Hands-free, the arms go with the trunk.

Each body's mass, mass centre (x, z from the rear contact, benchmark axes) and inertia
about its own mass centre (benchmark axes) go to `bike_lean_ros/data/riders/<rider>.yaml`,
which `model/catalog.py` reads: nothing at run time imports BicycleParameters or yeadon.
Run `python -m bike_lean_ros.codegen.riders` to rewrite it; `--check` exits 1 if the
committed file differs (both need bicycleparameters, a test dependency).
"""

import argparse
import contextlib
import io
import pathlib
import sys

DATA = pathlib.Path(__file__).resolve().parent.parent / 'data'
RAW = DATA / 'raw'
LOWER = ('J1', 'J2', 'K1', 'K2')
UPPER = ('P', 'T', 'C', 'A1', 'A2', 'B1', 'B2')
# Each rider's yeadon configuration (only its somersault, the trunk's forward lean, is
# kept: rider_on_bike solves the limbs for each bicycle): BicycleParameters' own for a
# bicycle where it has one, else the rider's default (Luke's is that of the Rigidcl, the
# one bicycle BicycleParameters seats him on). Charlie is not seated: yeadon 2.0.1 refuses
# his measurements (scaling his segments to his measured 78.75 kg stops at 78.74 kg).
RIDERS = {
    'Jason': ('JasonBrowserYeadonCFG.txt', {'Browserins': 'JasonBrowserinsYeadonCFG.txt',
                                            'Rigid': 'JasonRigidYeadonCFG.txt'}),
    'Luke': ('LukeRigidclYeadonCFG.txt', {}),
}

# The bicycles whose raw measurements seat a rider (the seat tube, seat post, bottom
# bracket and handlebar: hbb, lcs, lsp, lst, lamst, whb, LhbR, LhbF). The Fisher's and the
# Pista's lack them; the Benchmark's rear frame already holds its rider.
BICYCLES = ('Browser', 'Browserins', 'Crescendo', 'Rigid', 'Silver', 'Yellow', 'Yellowrev')
# yeadon's axes to the benchmark's (BicycleParameters' rider.py): x forward, z down.
TO_BICYCLE = ((0.0, -1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, -1.0))


def configuration(rider, bicycle):
    """Return the file name of the rider's yeadon configuration on the bicycle."""
    default, own = RIDERS[rider]
    return own.get(bicycle, default)


def seated(rider, bicycle):
    """Return (yeadon Human seated on the bicycle, its Measured and Benchmark parameters)."""
    from bicycleparameters import io as files
    from bicycleparameters import rider as riders
    measured = files.load_parameter_text_file(
        str(RAW / 'bicycles' / bicycle / 'RawData' / f'{bicycle}Measured.txt'))
    benchmark = files.load_parameter_text_file(
        str(DATA / 'bicycles' / f'{bicycle}Benchmark.txt'))
    folder = RAW / 'riders' / rider / 'RawData'
    with contextlib.redirect_stdout(io.StringIO()):     # BicycleParameters' chatter
        human = riders.rider_on_bike(benchmark, measured,
                                     str(folder / f'{rider}YeadonMeas.txt'),
                                     str(folder / configuration(rider, bicycle)), False)
    return human, measured, benchmark


def body(human, labels, measured, benchmark):
    """Mass, mass centre and inertia (benchmark axes) of yeadon segments taken together."""
    import numpy as np
    from bicycleparameters import rider as riders
    segments = [s for s in human.segments if s.label.split(':')[0] in labels]
    mass = sum(s.mass for s in segments)
    centre_yeadon = sum(s.mass * np.asarray(s.center_of_mass).reshape(3) for s in segments)
    centre_yeadon = centre_yeadon / mass
    rotation = np.array(TO_BICYCLE)
    inertia = np.zeros((3, 3))
    for s in segments:
        d = np.asarray(s.center_of_mass).reshape(3) - centre_yeadon
        inertia += np.asarray(s.inertia) + s.mass * (d @ d * np.eye(3) - np.outer(d, d))
    inertia = rotation @ inertia @ rotation.T
    centre = riders.yeadon_vec_to_bicycle_vec(centre_yeadon.reshape(3, 1), measured,
                                              benchmark).reshape(3)
    return {'mass': float(mass), 'x': float(centre[0]), 'y': float(centre[1]),
            'z': float(centre[2]), 'Ixx': float(inertia[0, 0]), 'Iyy': float(inertia[1, 1]),
            'Izz': float(inertia[2, 2]), 'Ixz': float(inertia[0, 2]),
            'Ixy': float(inertia[0, 1]), 'Iyz': float(inertia[1, 2])}


def hinge_height(human, measured, benchmark):
    """Height [m] of the hip joints (the origin of yeadon's pelvis) above the ground."""
    import numpy as np
    from bicycleparameters import rider as riders
    pelvis = next(s for s in human.segments if s.label.startswith('P:'))
    origin = riders.yeadon_vec_to_bicycle_vec(np.asarray(pelvis.pos).reshape(3, 1), measured,
                                              benchmark)
    return float(-origin[2, 0])


def generate(rider='Jason'):
    """Return the text of data/riders/<rider>.yaml."""
    import bicycleparameters
    import yeadon
    lines = [
        '# GENERATED FILE: DO NOT EDIT. Written by `python -m bike_lean_ros.codegen.riders`',
        f'# (bicycleparameters {bicycleparameters.__version__}, yeadon {yeadon.__version__})'
        ' from the measurements in',
        f'# bike_lean_ros/data/raw/ (BicycleParameters, BSD): {rider} seated on each bicycle'
        ' by',
        '# bicycleparameters.rider.rider_on_bike, split at the hip joints (codegen/riders.py).',
        '# SI units, benchmark axes (x forward, z down) from the rear contact; inertias about',
        "# each body's mass centre. hinge_height: the hip joints' height (the lean hinge, hR).",
        f'rider: {rider}',
        'bicycles:',
    ]
    for bicycle in BICYCLES:
        human, measured, benchmark = seated(rider, bicycle)
        lines += [f'  {bicycle}:',
                  f'    hinge_height: {hinge_height(human, measured, benchmark)!r}']
        for name, labels in (('lower', LOWER), ('upper', UPPER)):
            values = body(human, labels, measured, benchmark)
            lines.append(f'    {name}: {{' + ', '.join(f'{k}: {v!r}' for k, v in values.items())
                         + '}')
    return '\n'.join(lines) + '\n'


def main(argv=None):
    """Write data/riders/<rider>.yaml, or with --check compare it with the committed one."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--check', action='store_true',
                        help='exit 1 if the committed file differs from a fresh generation')
    args = parser.parse_args(argv)
    for rider in RIDERS:
        target = DATA / 'riders' / f'{rider.lower()}.yaml'
        text = generate(rider)
        if args.check:
            if not target.is_file() or target.read_text() != text:
                print(f'{target} is out of date: run python -m bike_lean_ros.codegen.riders',
                      file=sys.stderr)
                return 1
            print(f'{target} is up to date')
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text)
        print(f'wrote {target}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
