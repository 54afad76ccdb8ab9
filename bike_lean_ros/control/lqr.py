"""
LQR design with output weighting and set-point feedforward (Peterson & Hubbard 2008, Eqn 4-15).

    u = -K x + (K F + N) r,   [x_eq; u_eq] = [[A, B], [G, H]]^-1 [0; r],
    F: top 7 rows, right 2 columns;  N: bottom 2 rows, right 2 columns,

with K minimizing J = integral(z' Q z + u' R u) dt, z = G x (H = 0): the LQR on
Q_x = G' Q G. The reference r is (yaw rate, rear wheel rate) in rad/s, benchmark signs.

The Riccati equation is solved by scipy's `solve_continuous_are`, which is what
`control.lqr` calls without slycot (same K, to rounding): python-control itself takes about
1.5 s to import (matplotlib and scipy.signal come with it), and the controller node designs
at start and live, so it stays out of the node's start-up; scipy itself is imported only
when a design is computed (`control.designs` reads an earlier one's result).
"""

from dataclasses import dataclass

from bike_lean_ros.core import names
import numpy as np


class DesignError(ValueError):
    """An LQR that cannot be designed; the message says why."""


@dataclass
class Gains:
    """The controller of one design: u = -K x + (K F + N) r."""

    speed: float
    K: np.ndarray
    N: np.ndarray
    F: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    inputs: tuple = names.INPUTS     # the torques of u, in this order (names.ALL_INPUTS)

    @property
    def feedforward(self):
        """K F + N (inputs x 2), the gain of the reference."""
        return self.K @ self.F + self.N

    def as_dict(self):
        """Return a JSON-ready description in the model's state and input order."""
        ev = self.closed_loop_eigenvalues
        return {
            'speed': self.speed, 'states': list(names.STATES), 'inputs': list(self.inputs),
            'outputs': list(names.OUTPUTS), 'K': self.K.tolist(), 'N': self.N.tolist(),
            'F': self.F.tolist(), 'Q': self.Q.tolist(), 'R': self.R.tolist(),
            'closed_loop_eigenvalues': [[float(v.real), float(v.imag)] for v in ev],
        }


def _check_weights(q, r, n_outputs, n_inputs):
    q = np.atleast_2d(np.asarray(q, dtype=float))
    r = np.atleast_2d(np.asarray(r, dtype=float))
    if q.shape == (1, n_outputs):
        q = np.diag(q[0])
    if r.shape == (1, n_inputs):
        r = np.diag(r[0])
    if q.shape != (n_outputs, n_outputs) or r.shape != (n_inputs, n_inputs):
        raise DesignError(f'weights must be {n_outputs}x{n_outputs} (Q) and '
                          f'{n_inputs}x{n_inputs} (R), got {q.shape} and {r.shape}')
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(r))):
        raise DesignError('weights must be finite')
    if not np.allclose(q, q.T) or not np.allclose(r, r.T):
        raise DesignError('weights must be symmetric')
    if np.linalg.eigvalsh(q).min() < 0:
        raise DesignError(f'Q must be positive semi-definite (eigenvalues '
                          f'{np.linalg.eigvalsh(q)})')
    if np.linalg.eigvalsh(r).min() <= 0:
        raise DesignError(f'R must be positive definite (eigenvalues {np.linalg.eigvalsh(r)})')
    return q, r


def check_stabilizable(a, b, speed):
    """Raise DesignError if a mode with Re >= 0 cannot be moved by the inputs (PBH test)."""
    n = a.shape[0]
    for value in np.linalg.eigvals(a):
        if value.real >= -1e-9:
            rank = np.linalg.matrix_rank(np.hstack([a - value * np.eye(n), b]), tol=1e-9)
            if rank < n:
                raise DesignError(
                    f'not stabilizable at {speed} m/s: the mode with eigenvalue '
                    f'{value.real:.6g}{value.imag:+.6g}j is not reachable from the torques')


def feedforward_matrices(a, b, g, r=None):
    """
    F (n x p) and N (m x p) of Eqn 6-7; DesignError if no steady state reaches a reference.

    With as many inputs as outputs the steady state [x; u] of a reference is unique (the
    paper's inverse). With more inputs (the steer torque beside the rider lean torque) a
    family of steady turns reaches each reference; this takes the one of least input cost
    u' R u, the same weights the LQR puts on the torques: the KKT system of
    min u' R u subject to A x + B u = 0, G x = r.
    """
    n, m = b.shape
    p = g.shape[0]
    system = np.block([[a, b], [g, np.zeros((p, m))]])
    if m == p:
        if np.linalg.matrix_rank(system) < n + m:
            raise DesignError('[[A, B], [G, 0]] is singular: no unique steady state for a '
                              'reference (a transmission zero at s = 0)')
        inverse = np.linalg.inv(system)
        return inverse[:n, n:], inverse[n:, n:]
    if m < p or np.linalg.matrix_rank(system) < n + p:
        raise DesignError('[[A, B], [G, 0]] has rank below n + p: some references have no '
                          'steady state (fewer effective inputs than outputs)')
    r = np.eye(m) if r is None else np.asarray(r, dtype=float)
    cost = np.zeros((n + m, n + m))
    cost[n:, n:] = r
    kkt = np.block([[cost, system.T], [system, np.zeros((n + p, n + p))]])
    rhs = np.zeros((2 * n + m + p, p))
    rhs[n + m + n:] = np.eye(p)
    try:
        solution = np.linalg.solve(kkt, rhs)[:n + m]
    except np.linalg.LinAlgError:
        raise DesignError('the least-torque steady state is not unique (the torques leave '
                          'a direction of steady states unweighted)') from None
    return solution[:n], solution[n:]


def decoupled_blocks(a, b, q, r):
    """
    Split states and inputs into groups that no entry of A, B, Q or R couples.

    Returns a list of (state indices, input indices). Upright, the paper's model falls into
    the lateral block and the rear wheel block (the decoupling its Eqn 13-15 point out).
    """
    n, m = b.shape
    coupled = np.block([[(a != 0) | (q != 0), b != 0], [(b != 0).T, r != 0]])
    # The connected components of the undirected graph of `coupled`: reachability, squared
    # until it holds still (a 7..16-node graph; scipy.sparse.csgraph would do it too, but
    # importing scipy.sparse costs every controller's start 40-55 ms).
    reach = coupled | coupled.T | np.eye(n + m, dtype=bool)
    while True:
        wider = (reach.astype(np.int64) @ reach.astype(np.int64)) > 0
        if (wider == reach).all():
            break
        reach = wider
    firsts = reach.argmax(axis=1)     # each node's group, by the group's first member
    # Groups in the order of their first member, members in ascending order.
    blocks = []
    for first in np.unique(firsts):
        members = np.flatnonzero(firsts == first)
        blocks.append(([int(i) for i in members if i < n],
                       [int(i) - n for i in members if i >= n]))
    return blocks


def lqr(a, b, q, r):
    """Return the LQR gain K = R^-1 B' P and the closed-loop eigenvalues of A - B K."""
    # Imported here: a controller whose design `control.designs` has read starts without
    # scipy (importing scipy.linalg takes 0.3 s).
    from scipy import linalg
    p = linalg.solve_continuous_are(a, b, q, r)
    k = np.linalg.solve(r, b.T @ p)
    return k, np.linalg.eigvals(a - b @ k)


def lqr_by_blocks(a, b, q, r):
    """
    Solve the LQR of each decoupled block; the gain is exactly zero between blocks.

    A block with states but no input must already be stable (it cannot be moved); one with
    inputs but no state gets zero gain.
    """
    n, m = b.shape
    k = np.zeros((m, n))
    eigenvalues = []
    for states, inputs in decoupled_blocks(a, b, q, r):
        ix = np.ix_(states, states)
        if not inputs:
            eigenvalues.extend(np.linalg.eigvals(a[ix]))
            continue
        if not states:
            continue
        kb, eb = lqr(a[ix], b[np.ix_(states, inputs)], q[ix], r[np.ix_(inputs, inputs)])
        k[np.ix_(inputs, states)] = kb
        eigenvalues.extend(eb)
    return k, np.array(eigenvalues)


def design_lqr(linear_model, output_weights, input_weights, state_weights=None):
    """
    Design the paper's controller on a `LinearModel`: returns Gains(K, N, F, ...).

    `state_weights` ({state name: weight}) adds to the diagonal of Q_x = G' Q G; the
    paper's design has none (the reference model of `modes.LeanSteer` weights the rider
    lean).
    """
    a, b, g = linear_model.A, linear_model.B, linear_model.G
    q, r = _check_weights(output_weights, input_weights, g.shape[0], b.shape[1])
    check_stabilizable(a, b, linear_model.speed)
    q_states = g.T @ q @ g
    for name, weight in (state_weights or {}).items():
        i = linear_model.states.index(name)
        q_states[i, i] += weight
    q_states = 0.5 * (q_states + q_states.T)  # exactly symmetric, as the Riccati solver wants
    try:
        k, closed_loop = lqr_by_blocks(a, b, q_states, r)
    except (ValueError, np.linalg.LinAlgError) as error:
        raise DesignError(f'LQR design failed at {linear_model.speed} m/s: {error}') from None
    f, n = feedforward_matrices(a, b, g, r)
    return Gains(linear_model.speed, np.asarray(k), n, f, q, r, np.asarray(closed_loop),
                 tuple(linear_model.inputs))


def design_lqi(linear_model, output_weights, input_weights, integral_weights):
    """LQR on the model with integral states xi' = z - r: returns (Gains, K_integral)."""
    a, b, g = linear_model.A, linear_model.B, linear_model.G
    q, r = _check_weights(output_weights, input_weights, g.shape[0], b.shape[1])
    qi, _ = _check_weights(integral_weights, np.eye(b.shape[1]), g.shape[0], b.shape[1])
    n, m = b.shape
    p = g.shape[0]
    a_aug = np.block([[a, np.zeros((n, p))], [g, np.zeros((p, p))]])
    b_aug = np.vstack([b, np.zeros((p, m))])
    check_stabilizable(a_aug, b_aug, linear_model.speed)
    q_aug = np.zeros((n + p, n + p))
    q_aug[:n, :n] = g.T @ q @ g
    q_aug[n:, n:] = qi
    q_aug = 0.5 * (q_aug + q_aug.T)
    try:
        k_aug, closed_loop = lqr_by_blocks(a_aug, b_aug, q_aug, r)
    except (ValueError, np.linalg.LinAlgError) as error:
        raise DesignError(f'LQI design failed at {linear_model.speed} m/s: {error}') from None
    f, n_ff = feedforward_matrices(a, b, g, r)
    gains = Gains(linear_model.speed, np.asarray(k_aug)[:, :n], n_ff, f, q, r,
                  np.asarray(closed_loop), tuple(linear_model.inputs))
    return gains, np.asarray(k_aug)[:, n:]
