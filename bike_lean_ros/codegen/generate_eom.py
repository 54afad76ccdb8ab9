"""
Derive the equations of motion of the bicycle with a leaning rider and write them as code.

This is the readable statement of the model (Peterson & Hubbard 2008, built on the Whipple
benchmark bicycle of Meijaard et al. 2007), derived with sympy.physics.mechanics:

* Frames: ground N (x forward, y right, z down), yaw frame A, lean frame L, rear frame C
  (yaw, then lean, then pitch), steer-axis frame D (C tilted by the head angle lam), fork
  frame E (D turned by the steer angle about the steer axis), the rider's upper body frame
  BRf (C turned by the rider lean about the hinge axis c1, horizontal and in the frame plane
  in the upright state), and the wheels' frames turned about their axles.
* Bodies: rear wheel R, rear frame with the rider's legs BF, the rider's upper body BR,
  fork and handlebar H, front wheel F.
* Coordinates q = [x, y, yaw, lean, pitch, rear_wheel_angle, steer, front_wheel_angle,
  rider_lean], with generalized speeds u = dq/dt.
* Constraints: knife-edge wheels rolling without slip. The rear contact point P is at
  (x, y) on the ground and the rear wheel centre above it at -rR * l3; the front contact
  point lies on the ground (the holonomic constraint that fixes the pitch); the material
  points of both wheels at their contacts have zero velocity (two rows for the rear wheel,
  three for the front wheel: its vertical row is the time derivative of the holonomic
  constraint), five velocity constraints A(q) u = 0 in all.
* Loads: gravity on every body; tau_phi_r on BR about c1 with its reaction on BF, and
  there too the hinge's passive spring and damper, -(k9 rider_lean + c9 d/dt rider_lean)
  (Moore 2012's leaning rider; k9 = c9 = 0 unless a bicycle gives them);
  tau_theta_r on R about c2 with its reaction on BF; the steer torque tau_delta on the
  fork and handlebar H about the steer axis (positive in the benchmark's positive steer
  direction, d3 of frame D) with its reaction on the rear frame BF (Meijaard 2007's T_delta).

Kane's method: for each body the generator emits the partial velocities of its mass centre
and its partial angular velocities (the Jacobians Jv, Jw with respect to u), the parts of
its accelerations that do not depend on du/dt, and its inertia matrix. The runtime
(`bike_lean_ros.model.bicycle`) forms the generalized inertia and active forces
Fr* + Fr = 0 from them and eliminates the dependent speeds of the constraints numerically
(Kane's nonholonomic form, Fr~ = Fr + Ars^T Fs), which keeps the generated code small and
the small linear solves exact rather than expanded symbolically.

All vectors are expressed in the yaw frame A, so no generated expression depends on x, y or
the wheel angles, and the yaw only through the contact velocity (dx/dt, dy/dt along N); and
the wheels' inertias are written in the frames that do not spin with the wheels (they are
symmetric about their axles).

Run `python -m bike_lean_ros.codegen.generate_eom` to rewrite
`bike_lean_ros/model/_generated_eom.py`; `--check` exits 1 if the committed file differs.
The output depends on the sympy version pinned in requirements-dev.txt.
"""

import argparse
import os
import pathlib
import subprocess
import sys

# The generated module is not linted (one long expression a line). Spelled in two parts,
# so that flake8 does not take it as a directive for this file, which it lints.
NO_LINT = '# flake8' + ': noqa'
TARGET = pathlib.Path(__file__).resolve().parent.parent / 'model' / '_generated_eom.py'

# Parameter names in the order the generated functions receive them (config/bicycle.yaml).
PARAMETER_NAMES = (
    'w', 'c', 'lam', 'g',
    'rR', 'mR', 'IRxx', 'IRyy',
    'mBF', 'xBF', 'zBF', 'IBFxx', 'IBFyy', 'IBFzz', 'IBFxz',
    'mBR', 'xBR', 'zBR', 'IBRxx', 'IBRyy', 'IBRzz', 'IBRxz', 'hR',
    'xH', 'zH', 'mH', 'IHxx', 'IHyy', 'IHzz', 'IHxz',
    'rF', 'mF', 'IFxx', 'IFyy',
    'k9', 'c9',
)

COORDINATES = ('x', 'y', 'yaw', 'lean', 'pitch', 'rear_wheel_angle', 'steer',
               'front_wheel_angle', 'rider_lean')
BODIES = ('R', 'BF', 'BR', 'H', 'F')


def derive():
    """Return the symbolic quantities of the model, keyed by the name of the function."""
    import sympy as sm
    import sympy.physics.mechanics as me

    p = {name: sm.Symbol(name) for name in PARAMETER_NAMES}
    q = me.dynamicsymbols(' '.join(COORDINATES))
    t = me.dynamicsymbols._t
    qd = [qi.diff(t) for qi in q]
    bike = _geometry(p, q)
    quantities = _kane_terms(bike, p, qd)
    quantities.update(_velocity_constraints(bike, qd, t))
    pitch = q[COORDINATES.index('pitch')]
    # Holonomic constraint: the height of the front contact, zero on the ground.
    front_contact_point = bike.Fo.locatenew('Fc', p['rF'] * bike.down_in_wheel_plane)
    holonomic = front_contact_point.pos_from(bike.origin).dot(bike.N.z)
    # Heights of the mass centres above the ground (for the potential energy).
    heights = sm.Matrix([-bike.mass_centres[name].pos_from(bike.origin).dot(bike.N.z)
                         for name in BODIES])

    plain = {qi: sm.Symbol(name) for qi, name in zip(q, COORDINATES)}
    plain_rates = {qdi: sm.Symbol(name + '_d') for qdi, name in zip(qd, COORDINATES)}

    def to_plain(expr):
        return sm.Matrix(expr).xreplace(plain_rates).xreplace(plain)

    dynamics = [to_plain(quantities[k]) for k in sorted(quantities)]
    return {
        'keys': sorted(quantities),
        'dynamics': dynamics,
        'holonomic': (to_plain(sm.Matrix([holonomic])),
                      to_plain(sm.Matrix([holonomic.diff(pitch)]))),
        'heights': to_plain(heights),
        'input_forces': to_plain(sm.simplify(_input_forces(bike, qd))),
    }


def _geometry(p, q):
    """Return the frames, points, mass centres and inertias of the bicycle (a namespace)."""
    import types

    import sympy as sm
    import sympy.physics.mechanics as me

    x, y, yaw, lean, pitch, theta_r, steer, theta_f, rider_lean = q
    w, c, lam, rR, rF, hR = (p[k] for k in ('w', 'c', 'lam', 'rR', 'rF', 'hR'))
    b = types.SimpleNamespace()
    # Frames.
    b.N = N = me.ReferenceFrame('N')
    b.A = A = N.orientnew('A', 'Axis', [yaw, N.z])
    b.L = L = A.orientnew('L', 'Axis', [lean, A.x])
    b.C = C = L.orientnew('C', 'Axis', [pitch, L.y])
    b.Rf = Rf = C.orientnew('Rf', 'Axis', [theta_r, C.y])
    b.D = D = C.orientnew('D', 'Axis', [lam, C.y])
    b.E = E = D.orientnew('E', 'Axis', [steer, D.z])
    b.Ff = Ff = E.orientnew('Ff', 'Axis', [theta_f, E.y])
    # The fork's inertia is given along the rear frame's axes with zero steer.
    Hf = E.orientnew('Hf', 'Axis', [-lam, E.y])
    b.BRf = BRf = C.orientnew('BRf', 'Axis', [rider_lean, C.x])

    # Points. Positions in the upright state follow Meijaard 2007 (from the rear contact).
    b.origin = me.Point('O')
    P = b.origin.locatenew('P', x * N.x + y * N.y)          # rear contact point
    b.Ro = Ro = P.locatenew('Ro', -rR * L.z)                 # rear wheel centre
    # Steer axis: d1 from the rear wheel centre at right angles to it, d2 along it,
    # d3 the fork offset (Moore 2012, from w, c, lam, rR, rF).
    d1 = sm.cos(lam) * (c + w - rR * sm.tan(lam))
    d3 = -sm.cos(lam) * (c - rF * sm.tan(lam))
    d2 = (rR + d1 * sm.sin(lam) - rF + d3 * sm.sin(lam)) / sm.cos(lam)
    b.Fo = Fo = Ro.locatenew('Fo', d1 * D.x + d2 * D.z + d3 * E.x)   # front wheel centre
    # Front contact: from the centre, the unit vector in the wheel plane that points down.
    down = E.y.cross(A.z.cross(E.y))
    b.down_in_wheel_plane = down / sm.sqrt(down.dot(down))
    hinge = Ro.locatenew('hinge', (rR - hR) * C.z)   # a point on the rider lean axis
    b.mass_centres = {
        'R': Ro,
        'BF': Ro.locatenew('BFo', p['xBF'] * C.x + (p['zBF'] + rR) * C.z),
        'BR': hinge.locatenew('BRo', p['xBR'] * BRf.x + (p['zBR'] + hR) * BRf.z),
        'H': Fo.locatenew('Ho', (p['xH'] - w) * Hf.x + (p['zH'] + rF) * Hf.z),
        'F': Fo,
    }
    b.body_frames = {'R': Rf, 'BF': C, 'BR': BRf, 'H': Hf, 'F': Ff}
    # Frames in which each body's inertia is constant (the wheels' are symmetric about their
    # axles, so the frames that do not spin with them serve): rotational terms go there.
    b.inertia_frames = {'R': C, 'BF': C, 'BR': BRf, 'H': Hf, 'F': E}
    b.inertias = {
        'R': me.inertia(C, p['IRxx'], p['IRyy'], p['IRxx']),
        'BF': me.inertia(C, p['IBFxx'], p['IBFyy'], p['IBFzz'], 0, 0, p['IBFxz']),
        'BR': me.inertia(BRf, p['IBRxx'], p['IBRyy'], p['IBRzz'], 0, 0, p['IBRxz']),
        'H': me.inertia(Hf, p['IHxx'], p['IHyy'], p['IHzz'], 0, 0, p['IHxz']),
        'F': me.inertia(E, p['IFxx'], p['IFyy'], p['IFxx']),
    }
    return b


def _kane_terms(b, p, qd):
    """
    Return J, K and the body force terms of Kane's equations (a dict of matrices).

    Fr + Fr* = 0, with the generalized speeds u = dq/dt: for each body the partial
    velocities Jv (of the mass centre) and Jw (angular), the accelerations
    a = Jv du/dt + av, alpha = Jw du/dt + aw, and
      Fr + Fr* = sum_b Jv' m (g n3 - a) - Jw' (I alpha + w x I w) = f - M du/dt,
    so with J = [Jv_b...; Jw_b...] and K = [m Jv_b...; I Jw_b...] (30x9 each),
    translations in the yaw frame A and each body's rotation in a frame where its
    inertia is constant (Euler's equations hold in any basis),
      M = J' K,  f = J' [m (g n3 - av)...; -(I aw + w x I w)...] + input forces.
    """
    import sympy as sm
    import sympy.physics.mechanics as me

    zero_qdd = {qdi.diff(me.dynamicsymbols._t): 0 for qdi in qd}
    n3 = sm.Matrix([0, 0, 1])
    passive = _passive_hinge_torque(b, p, qd)
    rates = sm.Matrix(qd)
    jv_rows, jw_rows, k_v_rows, k_w_rows, f_v, f_w = [], [], [], [], [], []
    for name in BODIES:
        v = b.mass_centres[name].pos_from(b.origin).dt(b.N)
        omega_vector = b.body_frames[name].ang_vel_in(b.N)
        frame = b.inertia_frames[name]
        inertia = b.inertias[name].to_matrix(frame)
        mass = p[f'm{name}']
        jv = v.to_matrix(b.A).jacobian(qd)
        jw = omega_vector.to_matrix(frame).jacobian(qd)
        av = v.dt(b.N).to_matrix(b.A).xreplace(zero_qdd)
        aw = omega_vector.dt(b.N).to_matrix(frame).xreplace(zero_qdd)
        omega = jw * rates
        jv_rows.append(jv)
        jw_rows.append(jw)
        k_v_rows.append(mass * jv)
        k_w_rows.append(inertia * jw)
        f_v.append(mass * (p['g'] * n3 - av))
        f_w.append(-(inertia * aw + omega.cross(inertia * omega))
                   + passive.get(name, sm.zeros(3, 1)))
    return {
        'J': sm.Matrix.vstack(*jv_rows, *jw_rows),
        'K': sm.Matrix.vstack(*k_v_rows, *k_w_rows),
        'force_terms': sm.Matrix.vstack(*f_v, *f_w),
    }


def _passive_hinge_torque(b, p, qd):
    """
    Return the hinge's spring and damper as torques on BR and BF, in their inertia frames.

    T = -(k9 rider_lean + c9 d/dt rider_lean) about c1 on BR, -T on BF: its generalized
    force is T on the rider lean alone (the partial angular velocities of BR and BF differ
    by c1 in the rider lean's column).
    """
    import sympy as sm

    rate = qd[COORDINATES.index('rider_lean')]
    torque = -(p['k9'] * rate.expr + p['c9'] * rate)

    def along_c1(frame):
        return sm.Matrix([b.C.x.dot(e) for e in (frame.x, frame.y, frame.z)])
    return {'BR': torque * along_c1(b.inertia_frames['BR']),
            'BF': -torque * along_c1(b.inertia_frames['BF'])}


def _velocity_constraints(b, qd, t):
    """Return the constraint matrix A(q) and d/dt(A) u at du/dt = 0 (a dict)."""
    import sympy as sm

    rR, rF = sm.Symbol('rR'), sm.Symbol('rF')
    zero_qdd = {qdi.diff(t): 0 for qdi in qd}
    # The wheels' material points at the contacts do not move.
    rear_contact = (b.Ro.pos_from(b.origin).dt(b.N)
                    + b.Rf.ang_vel_in(b.N).cross(rR * b.L.z))
    front_contact = (b.Fo.pos_from(b.origin).dt(b.N)
                     + b.Ff.ang_vel_in(b.N).cross(rF * b.down_in_wheel_plane))
    constraint = sm.Matrix([rear_contact.dot(b.A.x), rear_contact.dot(b.A.y),
                            front_contact.dot(b.A.x), front_contact.dot(b.A.y),
                            front_contact.dot(b.A.z)])
    constraint_matrix = constraint.jacobian(qd)
    return {
        'constraint_matrix': constraint_matrix,
        'constraint_rate': (constraint_matrix * sm.Matrix(qd)).diff(t).xreplace(zero_qdd),
    }


def _input_forces(b, qd):
    """
    Return the generalized active forces of the input torques, one column per input.

    Each torque acts on a body about an axis, with its reaction on the rear frame C, so its
    generalized force is the partial angular velocity of the body relative to C along the
    axis.
    """
    import sympy as sm

    def torque_column(body_frame, axis):
        return (body_frame.ang_vel_in(b.N) - b.C.ang_vel_in(b.N)).to_matrix(b.A).jacobian(
            qd).T * axis.to_matrix(b.A)
    return sm.Matrix.hstack(torque_column(b.BRf, b.C.x),   # rider lean torque
                            torque_column(b.Rf, b.C.y),    # rear wheel torque
                            torque_column(b.E, b.D.z))     # steer torque


def _emit_function(name, args, doc, matrices, shapes_comment, nonzero_name=None):
    """
    Python source of a function that returns the entries of `matrices`, flattened.

    With `nonzero_name` only the entries that are not identically zero are returned, and
    the module constant of that name lists their positions in the flat layout.
    """
    import sympy as sm
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({'fully_qualified_modules': False, 'standard': 'python3'})
    flat = [entry for m in matrices for entry in m]
    positions = tuple(i for i, e in enumerate(flat) if e != 0) if nonzero_name else None
    if positions is not None:
        flat = [flat[i] for i in positions]
    replacements, reduced = sm.cse(flat, symbols=sm.numbered_symbols('t'), order='canonical')
    lines = [f'    def {name}({", ".join(args)}):', f'        """{doc}"""',
             f'        {", ".join(PARAMETER_NAMES)}, = p']
    for symbol, expr in replacements:
        lines.append(f'        {symbol} = {printer.doprint(expr)}')
    lines.append(f'        # {shapes_comment}')
    lines.append('        return (')
    for expr in reduced:
        # Constant entries as floats, so that every function returns floats only (numba
        # compiles a tuple of one type into an array).
        text = repr(float(expr)) if expr.is_number else printer.doprint(expr)
        lines.append(f'            {text},')
    lines.append('        )')
    return '\n'.join(lines), positions


def generate(model=None):
    """Return the source text of the generated module (of `derive()`'s result `model`)."""
    import sympy as sm

    model = derive() if model is None else model
    config = ('lean', 'pitch', 'steer', 'rider_lean')
    rates = tuple(name + '_d' for name in COORDINATES)
    # The yaw enters only through the contact velocity (dx/dt, dy/dt in N seen in A).
    dyn_args = ('yaw',) + config + rates + ('p',)
    used = set().union(*(m.free_symbols for m in model['dynamics']))
    ignorable = {name for name in COORDINATES if sm.Symbol(name) in used} - set(dyn_args)
    if ignorable:
        raise RuntimeError(f'dynamics depend on ignorable coordinates {sorted(ignorable)}')
    by_kind = {
        # Terms that depend on the configuration only.
        'configuration_terms': ['J', 'K', 'constraint_matrix'],
        # Terms that depend on the speeds too.
        'velocity_terms': ['force_terms', 'constraint_rate'],
    }
    matrices = dict(zip(model['keys'], model['dynamics']))
    input_forces = model['input_forces']
    if input_forces.free_symbols:
        raise RuntimeError("the input torques' generalized forces depend on the state")
    layouts = {kind: tuple((k, matrices[k].shape) for k in names)
               for kind, names in by_kind.items()}
    functions = [
        _emit_function(
            'configuration_terms', ('yaw',) + config + ('p',),
            'J and K (M = J^T K) and the constraint matrix A, flattened row-major.',
            [matrices[k] for k in by_kind['configuration_terms']],
            'the entries of CONFIGURATION_LAYOUT at CONFIGURATION_NONZERO',
            nonzero_name='CONFIGURATION_NONZERO'),
        _emit_function(
            'velocity_terms', dyn_args,
            'Body force terms b (f = J^T b) and d/dt(A) u at du/dt = 0, flattened.',
            [matrices[k] for k in by_kind['velocity_terms']],
            'the entries of VELOCITY_LAYOUT at VELOCITY_NONZERO',
            nonzero_name='VELOCITY_NONZERO'),
        _emit_function(
            'holonomic', ('lean', 'pitch', 'steer', 'p'),
            'Height of the front contact point (zero on the ground) and its pitch derivative.',
            model['holonomic'], 'height [m], d height / d pitch [m/rad]'),
        _emit_function(
            'heights', config + ('p',),
            'Heights of the mass centres above the ground [m], in the order of BODIES.',
            [model['heights']], 'one height per body'),
    ]
    header = _header(sm.__version__, layouts, functions, input_forces)
    body = '\n\n'.join(source for source, _ in functions)
    footer = ('\n\n    return {\n' + ''.join(f"        '{n}': {n},\n" for n in (
        'configuration_terms', 'velocity_terms', 'holonomic', 'heights'))
        + '    }\n')
    return header + body + footer


def _header(sympy_version, layouts, functions, input_forces):
    """Return the generated module's text before its functions."""
    return f'''# GENERATED FILE: DO NOT EDIT.
# Written by `python -m bike_lean_ros.codegen.generate_eom` (sympy {sympy_version}) from the
# derivation in bike_lean_ros/codegen/generate_eom.py; run it again to regenerate, and
# `python -m bike_lean_ros.codegen.generate_eom --check` to check this file is up to date.
{NO_LINT}
"""
Generated equations of motion of the bicycle with a leaning rider (see generate_eom.py).

`build(sin, cos, tan, sqrt)` returns the functions bound to the given elementary
functions: math's for speed, cmath's for complex-step differentiation.
"""

PARAMETER_NAMES = {PARAMETER_NAMES!r}
COORDINATES = {COORDINATES!r}
BODIES = {BODIES!r}
# Blocks of the flat outputs, row-major; the functions return only the entries that are not
# identically zero, at these positions of the flat layout.
CONFIGURATION_LAYOUT = {layouts['configuration_terms']!r}
VELOCITY_LAYOUT = {layouts['velocity_terms']!r}
CONFIGURATION_NONZERO = {functions[0][1]!r}
VELOCITY_NONZERO = {functions[1][1]!r}
# Generalized forces of unit input torques: rows COORDINATES, columns the inputs (rider
# lean, rear wheel, steer torque).
INPUT_FORCES = {tuple(tuple(float(v) for v in input_forces.row(i)) for i in range(9))!r}


def build(sin, cos, tan, sqrt):
    """Return the generated functions bound to these elementary functions."""
'''


def main(argv=None):
    """Regenerate the module, or with --check compare it with the committed one."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true',
                        help='exit 1 if the committed module differs from a fresh generation')
    parser.add_argument('--output', type=pathlib.Path, default=TARGET)
    args = parser.parse_args(argv)
    if os.environ.get('PYTHONHASHSEED') != '0':
        # sympy's printing order of equal-ranked terms may follow the hash seed: fix it.
        env = dict(os.environ, PYTHONHASHSEED='0')
        return subprocess.call([sys.executable, '-m', 'bike_lean_ros.codegen.generate_eom']
                               + list(sys.argv[1:] if argv is None else argv), env=env)
    text = generate()
    if args.check:
        current = args.output.read_text() if args.output.exists() else ''
        if current != text:
            print(f'{args.output} is out of date: run python -m '
                  'bike_lean_ros.codegen.generate_eom', file=sys.stderr)
            return 1
        print(f'{args.output} is up to date')
        return 0
    args.output.write_text(text)
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
