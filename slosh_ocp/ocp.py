"""Optimal maneuvers by direct collocation (Hermite–Simpson, IPOPT).

The transcription (:mod:`slosh_ocp.collocation`) is separated Hermite–Simpson on the implicit
equations of motion, with exact per-point derivatives. The driven input (a force for a velocity
change, a torque for a slew) is piecewise linear between the nodes: exactly what the CSV driver
and the re-simulation use, and what Hermite–Simpson integrates to fourth order.

Problems: ``dv`` (velocity change along a body axis, |F| <= Fmax) and ``slew`` (rest-to-rest
rotation about a body axis, |M| <= Mmax), with a fixed or a free final time and an optional bound
on the input rate. The cost is a weighted sum the user chooses (:class:`Objective`): maneuver time,
control effort and the slosh energy left at the end. The end is slosh-free (every slosh state
zero), reachable (the slosh the input reaches at first order zero, the second-order rest left to
the energy weight) or free (all of it left so). A velocity change is met in the whole vehicle's
momentum (body and liquid): the velocity of its mass centre. Defaults: effort for a fixed final time; time plus a 1e-4
effort regularisation for minimum time.

Initial point: the minimum-energy input of the model linearised about rest (controllability
Gramian), aimed twice at the nonlinear model's end state, so IPOPT starts next to the answer; a
ZVD-shaped driver at half the bound if that input exceeds the bound. Minimum time starts from the
fixed-time solution at the shaped driver's duration. States and accelerations are scaled by their
magnitudes along the guess, the input by its bound, the final time by the first horizon.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from .drivers import AXES, Driver, combine, step
from .shaping import zvd
from .collocation import ACCEL_STATES, Idle, Mesh, Objective, Scales, Terminal, transcribe
from .maneuver import slosh_energy, slosh_energy_matrix
from .simulate import simulate_rk4
from .spacecraft import Spacecraft

KINDS = ("dv", "slew")
#: End conditions: every slosh state zero; the slosh the input reaches at first order zero (the rest,
#: reached only through second-order coupling, left to the energy weight); or all of it left so.
ENDS = ("slosh-free", "reachable", "free")
#: Mesh intervals per shortest retained slosh period: twice the issue's minimum of 10, since the
#: re-simulated residual wave falls as h^4 (one tank, N = 3, dv 0.05 m/s in 20 s: 4.0e-6 m at 10,
#: 2.5e-7 m at 20, 1.6e-8 m at 40).
INTERVALS_PER_PERIOD = 20
#: Weight of the control effort in the minimum-time objective (regularises bang-bang arcs).
MIN_TIME_EFFORT_WEIGHT = 1e-4
#: IPOPT statuses accepted (the re-simulation, not the NLP, then judges the maneuver).
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class OCPError(RuntimeError):
    """The optimiser did not deliver a maneuver; ``status`` is the solver's (or the pre-check's)."""

    def __init__(self, message: str, status: str, iterations: int = 0) -> None:
        super().__init__(message)
        self.status = status
        self.iterations = iterations


def default_objective(tf: float | None) -> Objective:
    """Control effort for a fixed final time ``tf`` (s); for a free one (None), time plus a small
    effort regularisation."""
    return Objective(effort=1.0) if tf is not None else Objective(time=1.0, effort=MIN_TIME_EFFORT_WEIGHT)


@dataclass(frozen=True)
class Maneuver:
    """What to do: ``kind`` "dv" (``amount`` m/s along ``axis``) or "slew" (``amount`` rad about
    ``axis``); ``umax`` N or N m; ``tf`` s (None: free final time); ``rate_max`` N/s or N m/s;
    ``end`` one of :data:`ENDS`; ``objective`` the cost weights (None: the defaults, effort for a
    fixed ``tf``, time with a 1e-4 effort regularisation for a free one)."""

    kind: str
    axis: str
    amount: float
    umax: float
    tf: float | None = None
    rate_max: float | None = None
    end: str = "slosh-free"
    objective: Objective | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"--maneuver = {self.kind!r}: must be one of {', '.join(KINDS)}")
        if self.axis not in ("x", "y", "z") or (self.kind == "slew" and self.axis == "z"):
            allowed = "x, y" if self.kind == "slew" else "x, y, z"
            raise ValueError(f"--axis = {self.axis!r}: must be one of {allowed} for {self.kind}")
        if not (math.isfinite(self.amount) and self.amount != 0):
            raise ValueError(f"--amount = {self.amount!r}: must be a finite nonzero number (m/s or rad)")
        if self.kind == "slew" and abs(self.amount) > math.pi:
            raise ValueError(f"--amount = {self.amount!r}: a slew must be within +-pi rad")
        if not (math.isfinite(self.umax) and self.umax > 0):
            raise ValueError(f"--fmax = {self.umax!r}: must be a finite number > 0 (N or N m)")
        if self.tf is not None and not (math.isfinite(self.tf) and self.tf > 0):
            raise ValueError(f"--tf = {self.tf!r}: must be a finite number > 0 (s)")
        if self.rate_max is not None and not (math.isfinite(self.rate_max) and self.rate_max > 0):
            raise ValueError(f"--rate-max = {self.rate_max!r}: must be a finite number > 0")
        if self.end not in ENDS:
            raise ValueError(f"--end = {self.end!r}: must be one of {', '.join(ENDS)}")
        weights = self.weights
        for name in ("time", "effort", "energy"):
            value = getattr(weights, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"--{name}-weight = {value!r}: must be a finite number >= 0")
        if self.tf is not None and weights.time > 0:
            raise ValueError(f"--time-weight = {weights.time!r}: the maneuver time is a cost only with "
                             "--min-time (a free final time); with --tf it must be 0")
        if self.tf is None and weights.time == 0:
            raise ValueError("--time-weight = 0: with --min-time the time weight must be > 0")
        if self.tf is not None and weights.effort == 0 and weights.energy == 0:
            raise ValueError("--effort-weight = 0 and --energy-weight = 0: with --tf at least one must be > 0")

    @property
    def channel(self) -> int:
        return AXES[self.axis] + (3 if self.kind == "slew" else 0)

    @property
    def weights(self) -> Objective:
        """The cost weights, defaults resolved."""
        return self.objective if self.objective is not None else default_objective(self.tf)


@dataclass(frozen=True)
class OCPSolution:
    """The optimal maneuver: the driver, tf (s), the objective (s), IPOPT's status and iteration
    count (both stages for minimum time), the wall time of the whole call (s) and the mesh."""

    driver: Driver
    tf: float
    objective: float
    status: str
    iterations: int
    solve_time_s: float
    intervals: int
    t: np.ndarray  #: mesh nodes
    X: np.ndarray  #: (nx, K + 1) states at the nodes (the NLP's prediction)
    guess: str  #: "minimum-energy" (linear model) or "shaped" (ZVD); minimum time: how tf was found, from what
    timings: dict[str, float]  #: IPOPT's wall seconds per callback (nlp_jac_g, nlp_hess_l, ...)


def shortest_period(sc: Spacecraft) -> float:
    """Shortest tank-fixed slosh period retained in the model (s)."""
    top = max(max(t.model.lateral.omega[-1], t.model.axisymmetric.omega[-1]) for t in sc.tanks)
    return 2.0 * math.pi / top


def intervals_needed(sc: Spacecraft, tf: float, per_period: int = INTERVALS_PER_PERIOD) -> int:
    """Mesh intervals for a horizon of ``tf`` (s): ``per_period`` per shortest slosh period, at least 20."""
    return max(20, math.ceil(per_period * tf / shortest_period(sc)))


def _first_mode(sc: Spacecraft) -> float:
    """Lowest tank-fixed lateral frequency (rad/s) over the tanks."""
    return min(t.model.lateral.omega[0] for t in sc.tanks)


def _axis_inertia(sc: Spacecraft, axis: str) -> float:
    """Moment of inertia about a body axis through o, liquid frozen (kg m^2)."""
    k = AXES[axis]
    return float(np.asarray(sc.config.inertia_kg_m2)[k, k]) + float(sc.liquid_frozen[3 + k, 3 + k])


def guess_driver(sc: Spacecraft, man: Maneuver) -> Driver:
    """A ZVD-shaped driver at half the bound achieving the maneuver (rigid-body estimate)."""
    shaper = zvd(_first_mode(sc))
    if man.kind == "dv":
        level = 0.5 * man.umax * math.copysign(1.0, man.amount)
        pulse = sc.total_mass_kg * abs(man.amount) / (0.5 * man.umax)
        return shaper.apply(step(level, pulse, man.axis))
    J = _axis_inertia(sc, man.axis)
    half = math.sqrt(abs(man.amount) * J / (0.5 * man.umax))  # bang-bang at half the bound
    level = 0.5 * man.umax * math.copysign(1.0, man.amount)
    axis = "m" + man.axis
    accel, brake = step(level, half, axis), step(-level, 2 * half, axis)
    first = shaper.apply(accel)
    second = shaper.apply(Driver("brake", np.concatenate([[0.0], brake.times[1:]]),
                                 np.vstack([np.zeros(6), brake.values[1:]])))
    return combine(first, Driver(second.name, second.times + half, second.values), name="guess")


def end_conditions(sc: Spacecraft, man: Maneuver) -> dict[int, float]:
    """State index -> value at the end: a slew's attitude; for a slosh-free end also every slosh
    state zero and, for a slew, the body at rest. (The dv itself is :func:`terminal_condition`.)"""
    fixed: dict[int, float] = {}
    if man.kind == "slew":
        sigma = np.zeros(3)
        sigma[AXES[man.axis]] = math.tan(man.amount / 4.0)
        fixed.update({6 + n: sigma[n] for n in range(3)})
    if man.end != "slosh-free":
        return fixed
    for i in range(len(sc.tanks)):
        sl = sc.tank_slice(i)
        fixed.update({n: 0.0 for n in range(sl.start, sl.stop)})
    if man.kind == "slew":
        fixed.update({9 + n: 0.0 for n in range(3)})
    return fixed


def terminal_condition(sc: Spacecraft, man: Maneuver, tf_ref: float,
                       scales: Scales | None = None) -> Terminal | None:
    """The end conditions beyond fixed states, each scaled to O(1).

    dv: the inertial momentum along the axis is (m0 + m_L) * amount, i.e. the velocity change of
    the vehicle's mass centre. (The body velocity at o differs from it by the rotation a force off
    the mass centre cannot help leaving, and, for a free end, by the slosh left over.) Slew with a
    free or reachable end: the angular momentum is zero (a torque leaves the total linear momentum
    zero, so it is the same about every point), scaled by the axis inertia times the mean rate
    amount / tf_ref. A slosh-free slew needs none: the body and the liquid at rest have no
    momentum. A reachable end adds :func:`reachable_rows` (``scales`` needed) = 0.
    """
    if man.kind == "slew" and man.end == "slosh-free":
        return None
    x = ca.SX.sym("x", sc.nx)
    invariants = sc.invariants(x, sc.nominal_parameters)
    if man.kind == "dv":
        value = invariants[1][AXES[man.axis]] / (sc.total_mass_kg * abs(man.amount))
        target = np.array([math.copysign(1.0, man.amount)])
    else:
        value = invariants[2] / (_axis_inertia(sc, man.axis) * abs(man.amount) / tf_ref)
        target = np.zeros(3)
    if man.end == "reachable":
        rows = reachable_rows(sc, man.channel, tf_ref, scales)
        value, target = ca.vertcat(value, ca.DM(rows) @ x), np.append(target, np.zeros(rows.shape[0]))
    return Terminal(ca.Function("terminal", [x], [value]), target)


def _gramian(sc: Spacecraft, channel: int, tf: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, W): the model linearised about rest, input column ``channel``, and its controllability
    Gramian over ``tf`` (s), W = int_0^tf exp(A s) b b^T exp(A^T s) ds (Van Loan's exponential)."""
    A, B = (np.array(m) for m in sc.jacobians(sc.rest_state(), np.zeros(6), sc.nominal_parameters))
    b = B[:, channel]
    n = A.shape[0]
    van_loan = scipy.linalg.expm(np.block([[-A, np.outer(b, b)], [np.zeros((n, n)), A.T]]) * tf)
    return A, b, van_loan[n:, n:].T @ van_loan[:n, n:]


def reachable_rows(sc: Spacecraft, channel: int, tf: float, scales: Scales) -> np.ndarray:
    """Rows R (r x nx) with R x = 0 iff the slosh the input reaches at first order is at rest.

    In energy coordinates xi = L^T x_slosh (slosh energy |xi|^2 / 2, Q = L L^T) the slosh modes
    are orthogonal, and the reachable ones span the range of the Gramian's slosh block
    L^T W_ss L (eigenvalues above ``REACH_RCOND`` of the largest; by symmetry the rest are exactly
    zero at first order: identical tanks' difference modes, modes excited only at second order).
    R = U_r^T L^T, each row scaled to unit largest entry in the scaled variables x / S.
    """
    slosh = [n for i in range(len(sc.tanks)) for n in range(sc.tank_slice(i).start, sc.tank_slice(i).stop)]
    q, E = np.linalg.eigh(slosh_energy_matrix(sc)[np.ix_(slosh, slosh)])
    L = E * np.sqrt(np.maximum(q, 0.0))
    W = _gramian(sc, channel, tf)[2][np.ix_(slosh, slosh)]
    lam, U = np.linalg.eigh(L.T @ W @ L)
    reached = lam > REACH_RCOND * lam.max()
    rows = np.zeros((int(reached.sum()), sc.nx))
    rows[:, slosh] = U[:, reached].T @ L.T
    return rows / np.abs(rows * scales.state).max(axis=1, keepdims=True)


def _end_map(sc: Spacecraft, man: Maneuver, tf_ref: float) -> tuple[ca.Function, np.ndarray]:
    """Every end condition of the maneuver as one map ``e(x(tf)) = d``: the fixed states, then the
    terminal condition."""
    fixed, terminal = end_conditions(sc, man), terminal_condition(sc, man, tf_ref)
    x = ca.SX.sym("x", sc.nx)
    rows = sorted(fixed)
    parts, d = [x[rows]], [fixed[i] for i in rows]
    if terminal is not None:
        parts.append(terminal.function(x))
        d += terminal.target.tolist()
    return ca.Function("end", [x], [ca.vertcat(*parts)]), np.array(d)


def minimum_energy_driver(sc: Spacecraft, man: Maneuver, tf: float, intervals: int) -> Driver | None:
    """The least-effort input of the model linearised about rest that meets the end conditions
    at ``tf`` (s), piecewise linear through the mesh nodes; None if it exceeds the bound.

    With the finite-horizon controllability Gramian W (Van Loan's exponential) and the end
    conditions linearised about rest, C x(tf) = d (:func:`_end_map`), the input is
    u(t) = b^T exp(A^T (tf - t)) C^T nu with (C W C^T) nu = d (least squares: modes the input
    cannot reach by symmetry stay at zero). Near-optimal for a fixed-time maneuver of the
    nonlinear model, so IPOPT starts next to its answer.
    """
    A, b, gramian = _gramian(sc, man.channel, tf)
    n = A.shape[0]
    end_map, d = _end_map(sc, dataclasses.replace(man, end="slosh-free"), tf)
    x = ca.SX.sym("x", n)
    C = np.array(ca.Function("C", [x], [ca.jacobian(end_map(x), x)])(sc.rest_state()))
    reach = C.T @ np.linalg.pinv(C @ gramian @ C.T, rcond=1e-12)  # C^T nu = reach @ target
    step_back = scipy.linalg.expm(A.T * tf / intervals)
    t = tf / intervals * np.arange(intervals + 1)

    def driver(target: np.ndarray) -> Driver:
        y = reach @ target
        values = np.zeros((intervals + 2, 6))
        for k in range(intervals, -1, -1):  # u(t_k) = b^T exp(A^T (tf - t_k)) C^T nu
            values[k, man.channel] = b @ y
            y = step_back @ y
        return Driver("minimum-energy", np.append(t, t[-1]), values)

    target = d.copy()
    for _ in range(CORRECTIONS):  # aim off by the nonlinear model's miss
        guess = driver(target)
        if not np.all(np.isfinite(guess.values)) or np.abs(guess.values).max() > 0.95 * man.umax:
            return None
        end = simulate_rk4(sc, guess, tf, tf / (2 * intervals)).x[-1]
        target -= np.array(end_map(end)).ravel() - d
    return driver(target)


#: IPOPT options when the start is next to the answer (a fixed-time solve from the minimum-energy
#: input): a small initial barrier parameter; the constraint-Jacobian regularisation from the outset,
#: since symmetric layouts make it rank-deficient (identical tanks' difference modes cannot be
#: steered, yet both tanks' end states are fixed), which otherwise costs refactorisations with
#: thousands of delayed pivots; and the watchdog after 3 shortened steps instead of 10. Not for the
#: free-time solve straight from the fixed-time solution at the longer horizon, where they led
#: IPOPT to a different local optimum; they are for the bisection's trials and its polish.
NEAR_START_IPOPT = {"ipopt.mu_init": 1e-4, "ipopt.perturb_always_cd": "yes",
                    "ipopt.watchdog_shortened_iter_trigger": 3}
#: A state or body acceleration is idle (zero by the layout's symmetry) when it stays below this
#: fraction of the largest of its group along the guess: rounding leaves them at ~1e-27 of it,
#: where the smallest genuine (second-order) responses are ~1e-8.
IDLE_FRACTION = 1e-14
#: An idle set is accepted if, at the solution, the idle rows' scaled rates and residuals stay
#: below this (they are dropped from the NLP, so this is checked afterwards).
IDLE_CHECK = 1e-9
#: Gramian eigenvalues (energy coordinates) below this fraction of the largest count as unreachable.
REACH_RCOND = 1e-10
#: Minimum time (:func:`_shorten`): the free-time solve straight from the fixed-time one gets at most
#: DIRECT_MAX_ITER iterations, and its answer stands if the fixed-time problem PROBE shorter fails;
#: otherwise bisection on tf until the bracket is BISECTION_TOLERANCE of its upper end, each trial
#: a fixed-time solve of at most BISECTION_MAX_ITER iterations (a failure counts as infeasible).
DIRECT_MAX_ITER = 100
PROBE = 0.02
BISECTION_TOLERANCE = 5e-3
BISECTION_MAX_ITER = 60
#: Newton corrections of the minimum-energy guess's aim on the nonlinear model.
CORRECTIONS = 2
#: A state's scale is at least this fraction of the largest in its group (see :func:`_scale`).
SCALE_FLOOR = 1e-3


def _scale(values: np.ndarray, groups: list[list[int]]) -> np.ndarray:
    """Nominal magnitude of each column: its largest value along the guess, but at least
    ``SCALE_FLOOR`` times the largest of its group (quantities of one kind and unit), so that a
    state excited only at second order (1e-8 where its neighbours are 1e-2) does not blow the
    scaled Jacobian up; 1 for a group that stays zero."""
    peak = np.abs(values).max(axis=0)
    scale = np.ones_like(peak)
    for group in groups:
        top = peak[group].max()
        if top > 1e-12:
            scale[group] = np.maximum(peak[group], SCALE_FLOOR * top)
    return scale


def _state_groups(sc: Spacecraft) -> list[list[int]]:
    """Body position, velocity, attitude, rate; the tanks' potentials and wave heights."""
    groups = [list(range(k, k + 3)) for k in (0, 3, 6, 9)]
    potentials, waves = [], []
    for i in range(len(sc.tanks)):
        sl = sc.tank_slice(i)
        for n, name in enumerate(sc.state_names[sl], sl.start):
            (potentials if name.split(".")[-1][0] in "ab" else waves).append(n)
    return groups + [potentials, waves]


def _bounds(sc: Spacecraft, man: Maneuver, mesh: Mesh, scales: Scales,
            idle: Idle) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds: |u| <= u_max, tf within 0.05..5 x the guess's, rest at the start, the end
    conditions at the end (scaled), the idle states and accelerations zero everywhere."""
    lbx, ubx = np.full(mesh.size, -np.inf), np.full(mesh.size, np.inf)
    inputs = [mesh.input(j) for j in range(mesh.points)]
    lbx[inputs], ubx[inputs] = -1.0, 1.0
    if mesh.free_time:
        lbx[mesh.tf_index], ubx[mesh.tf_index] = 0.05, 5.0
    start_at_rest = [mesh.state(0, i) for i in range(sc.nx)]
    lbx[start_at_rest] = ubx[start_at_rest] = 0.0
    for state, value in end_conditions(sc, man).items():
        index = mesh.state(mesh.points - 1, state)
        lbx[index] = ubx[index] = value / scales.state[state]
    held = [mesh.state(j, i) for j in range(mesh.points) for i in idle.states]
    held += [mesh.accel(j, i) for j in range(mesh.points) for i in idle.accels]
    lbx[held] = ubx[held] = 0.0
    return lbx, ubx


def _initial_point(sc: Spacecraft, man: Maneuver, guess: Driver, tf: float,
                   K: int) -> tuple[np.ndarray, Scales, Idle]:
    """The guess simulated (RK4) at the 2K + 1 collocation points of [0, tf], scaled; the scales
    taken from it (states and accelerations by their group-floored magnitudes, the input by its
    bound); and the states and accelerations it leaves at zero by symmetry."""
    traj = simulate_rk4(sc, guess, tf, tf / (2 * K))
    u_points = traj.u  # from the right at each point, the last from the left (before the drop at tf)
    accel = np.array(sc.dynamics.map(traj.t.size)(traj.x.T, u_points.T, sc.nominal_parameters)).T[:, ACCEL_STATES]
    groups, accel_groups = _state_groups(sc), [[0, 1, 2], [3, 4, 5]]
    scales = Scales(_scale(traj.x, groups), _scale(accel, accel_groups), man.umax)
    ch = man.channel
    w0 = np.hstack([traj.x / scales.state, accel / scales.accel, u_points[:, ch:ch + 1] / man.umax]).ravel()
    return w0, scales, Idle(_idle(traj.x, groups), _idle(accel, accel_groups))


def _idle(values: np.ndarray, groups: list[list[int]]) -> tuple[int, ...]:
    """Columns that stay below ``IDLE_FRACTION`` of their group's largest value (all of a group
    that stays zero)."""
    peak = np.abs(values).max(axis=0)
    idle = [i for group in groups for i in group if peak[i] <= IDLE_FRACTION * peak[group].max()]
    return tuple(sorted(idle))


def _idle_motion(sc: Spacecraft, w: np.ndarray, mesh: Mesh, scales: Scales, man: Maneuver, idle: Idle) -> float:
    """Largest scaled rate of change (idle states) or equation residual (idle accelerations) at
    the solution's points: about zero if they are idle by symmetry, O(1) if not."""
    blocks = mesh.blocks(w)
    x, w_dot = blocks[:, :sc.nx] * scales.state, blocks[:, sc.nx:sc.nx + 6] * scales.accel
    u = np.zeros((mesh.points, 6))
    u[:, man.channel] = man.umax * blocks[:, -1]
    xdot, residual = (np.array(m).T for m in sc.implicit_dynamics.map(mesh.points)(
        x.T, u.T, w_dot.T, sc.nominal_parameters))
    motion = np.abs(xdot[:, list(idle.states)]) / scales.state[list(idle.states)] if idle.states else np.zeros(1)
    force = np.abs(residual[:, list(idle.accels)]) / man.umax if idle.accels else np.zeros(1)
    return float(max(motion.max(), force.max()))


def _collocate(sc: Spacecraft, man: Maneuver, K: int, tf_ref: float, scales: Scales, idle: Idle,
               w0: np.ndarray, max_iter: int, near: bool, stage: str) -> tuple[np.ndarray, float, dict]:
    """One IPOPT solve of the transcription from ``w0``: (w, objective in seconds, IPOPT's stats).
    ``near``: the start is next to the answer, so the barrier parameter starts small."""
    options = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": max_iter,
               "ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-10}
    if near:  # measured on the two-tank benchmark, K = 200: 17 -> 10 iterations, 24 -> 11 factorisations
        options.update(NEAR_START_IPOPT)
    nlp = transcribe(sc, man.channel, scales, K, man.tf, tf_ref, man.rate_max, man.weights, options,
                     slosh_energy_matrix(sc), terminal_condition(sc, man, tf_ref, scales), idle)
    lbx, ubx = _bounds(sc, man, nlp.mesh, scales, idle)
    result = nlp.solver(x0=w0, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg)
    stats = nlp.solver.stats()
    status = stats.get("return_status", "unknown")
    if status not in CONVERGED:
        raise OCPError(f"IPOPT did not find {stage}: {status} after {stats.get('iter_count', '?')} iterations",
                       status, int(stats.get("iter_count", 0)))
    objective = float(result["f"]) * (tf_ref if nlp.mesh.free_time else 1.0)  # back to seconds
    return np.array(result["x"]).ravel(), objective, stats


def solve(sc: Spacecraft, man: Maneuver, intervals: int | None = None, max_iter: int = 500,
          symmetry: bool = True) -> OCPSolution:
    """Solve the maneuver; raises :class:`OCPError` with the solver status when it fails.

    ``symmetry``: hold at zero, and drop from the NLP, the states and accelerations the guess
    leaves at zero by the layout's symmetry (checked at the solution, which is solved again in
    full if they moved). On the symmetric two-tank benchmark that is 18 of 48 states and 3 of 6
    accelerations, and it removes the structurally dependent end conditions on them.

    A fixed final time is solved from the minimum-energy input (or, above the bound, the shaped
    driver). A free final time starts from the fixed-time problem at the shaped driver's duration
    (least effort, the same end and energy price), then bisects on tf and polishes
    (:func:`_shorten`), all on one mesh sized for that first horizon, which leaves the answer more
    intervals per period than the default.
    """
    start = time.perf_counter()
    if man.kind == "dv" and man.tf is not None:
        needed = sc.total_mass_kg * abs(man.amount)
        if man.umax * man.tf < needed:
            raise OCPError(
                f"the horizon is too short: the largest impulse Fmax * tf = {man.umax * man.tf:.6g} N s is below "
                f"the demanded (m0 + m_L) * dv = {needed:.6g} N s", "Infeasible (impulse bound)")
    shaped = guess_driver(sc, man)
    tf_ref = man.tf if man.tf is not None else shaped.end_time
    K = intervals or intervals_needed(sc, tf_ref)
    fixed = man if man.tf is not None else dataclasses.replace(
        man, tf=tf_ref, objective=Objective(effort=1.0, energy=man.weights.energy))
    near = minimum_energy_driver(sc, fixed, tf_ref, K)
    guess = "minimum-energy" if near is not None else "shaped"
    w0, scales, idle = _initial_point(sc, fixed, near or shaped, tf_ref, K)
    idle = idle if symmetry else Idle()
    run = _staged(sc, man, fixed, K, tf_ref, scales, idle, w0, max_iter, near is not None)
    if (idle.states or idle.accels) and _idle_motion(sc, run.w, Mesh(sc.nx, K, False), scales, man, idle) > IDLE_CHECK:
        wrong = run.iterations  # not idle after all: solve all of it
        run = _staged(sc, man, fixed, K, tf_ref, scales, Idle(), w0, max_iter, near is not None)
        run.iterations += wrong
    if man.tf is None:
        guess = f"{run.method}, from the fixed-time solution at {tf_ref:.4g} s (from {guess})"
    blocks = Mesh(sc.nx, K, False).blocks(run.w)
    t = run.tf / K * np.arange(K + 1)
    values = np.zeros((K + 2, 6))
    values[:-1, man.channel] = man.umax * blocks[0::2, -1]
    end = Driver("optimal", np.append(t, t[-1]), values)  # drops to zero at tf
    return OCPSolution(end, run.tf, run.objective, run.stats.get("return_status", "unknown"), run.iterations,
                       time.perf_counter() - start, K, t, (blocks[0::2, :sc.nx] * scales.state).T, guess, run.timings)


@dataclass
class _Run:
    """Where a (staged) solve ended: the scaled points ``w`` (no tf entry), tf (s), objective (s),
    the last IPOPT stats, iterations and callback seconds summed over every solve, and how the
    free final time was found."""

    w: np.ndarray
    tf: float
    objective: float
    stats: dict
    iterations: int
    timings: dict[str, float]
    method: str = ""

    def add(self, stats: dict) -> None:
        self.iterations += int(stats.get("iter_count", 0))
        for key, value in _timings(stats).items():
            self.timings[key] = self.timings.get(key, 0.0) + value


def _staged(sc: Spacecraft, man: Maneuver, fixed: Maneuver, K: int, tf_ref: float, scales: Scales, idle: Idle,
            w0: np.ndarray, max_iter: int, near: bool) -> _Run:
    """The fixed-time solve; for a free final time, then the bisection and polish of
    :func:`_shorten`."""
    stage = "a maneuver" if man.tf is not None else "the fixed-time start of the minimum-time maneuver"
    w, objective, stats = _collocate(sc, fixed, K, tf_ref, scales, idle, w0, max_iter, near, stage)
    run = _Run(w, tf_ref, objective, stats, 0, {})
    run.add(stats)
    if man.tf is not None:
        return run
    return _shorten(sc, man, fixed, K, scales, idle, run, max_iter)


def _end_energy(sc: Spacecraft, w: np.ndarray, K: int, scales: Scales) -> float:
    """Slosh energy (J) at the last point of the scaled points ``w``."""
    return slosh_energy(sc, Mesh(sc.nx, K, False).blocks(w)[-1, :sc.nx] * scales.state)


def shortest_conceivable(sc: Spacecraft, man: Maneuver) -> float:
    """Rigid-body lower bound on the maneuver time (s): the impulse at the bound for a dv,
    bang-bang at the bound for a slew (liquid frozen)."""
    if man.kind == "dv":
        return sc.total_mass_kg * abs(man.amount) / man.umax
    return 2.0 * math.sqrt(abs(man.amount) * _axis_inertia(sc, man.axis) / man.umax)


def _shorten(sc: Spacecraft, man: Maneuver, fixed: Maneuver, K: int, scales: Scales, idle: Idle, run: _Run,
             max_iter: int) -> _Run:
    """Minimum time from a feasible fixed-time solution ``run`` on one mesh of K intervals.

    The free-time problem is nonconvex. First it is solved straight from ``run`` (at most
    ``DIRECT_MAX_ITER`` iterations); that answer is accepted if the fixed-time problem
    ``PROBE`` shorter is infeasible (it found no shorter maneuver nearby). Otherwise, from the
    shortest feasible solution so far: bisection on tf down to the rigid-body bound, each trial a
    fixed-time solve (nearly a convex QP: least effort, near-linear dynamics, box bounds) from the
    last feasible solution, a failure counting as infeasible; then the free-time problem is
    polished from the shortest feasible solution. If the polish fails, that solution is returned
    (within ``BISECTION_TOLERANCE`` of the bracket's lower end) and ``method`` says so.
    """
    def trial(tf: float, start: np.ndarray) -> _Run | None:
        try:
            w, objective, stats = _collocate(sc, dataclasses.replace(fixed, tf=tf), K, tf, scales, idle, start,
                                             BISECTION_MAX_ITER, True, "a fixed-time trial")
        except OCPError as failed:
            run.iterations += failed.iterations
            return None
        run.add(stats)
        return _Run(w, tf, objective, stats, run.iterations, run.timings)

    best, prefix = run, ""
    try:
        w, objective, stats = _collocate(sc, man, K, run.tf, scales, idle, np.append(run.w, 1.0),
                                         min(max_iter, DIRECT_MAX_ITER), False, "a minimum-time maneuver")
        run.add(stats)
        direct = _Run(w[:-1], run.tf * w[-1], objective, stats, run.iterations, run.timings, "free time directly")
        shorter = trial(direct.tf * (1.0 - PROBE), direct.w)
        if shorter is None:
            return dataclasses.replace(direct, iterations=run.iterations)
        best, prefix = shorter, f"free time directly gave {direct.tf:.4g} s, a shorter time was feasible; "
    except OCPError as failed:
        run.iterations += failed.iterations
    lo = shortest_conceivable(sc, man)
    while best.tf - lo > BISECTION_TOLERANCE * best.tf:
        tf = 0.5 * (lo + best.tf)
        found = trial(tf, best.w)
        if found is None:
            lo = tf
        else:
            best = found
    try:
        w, objective, stats = _collocate(sc, man, K, best.tf, scales, idle, np.append(best.w, 1.0), max_iter, True,
                                         "a minimum-time maneuver")
    except OCPError as failed:
        energy, weights = _end_energy(sc, best.w, K, scales), man.weights
        effort = best.objective - weights.energy * energy  # the trial's cost has effort weight 1
        cost = weights.time * best.tf + weights.effort * effort + weights.energy * energy
        return _Run(best.w, best.tf, cost, best.stats, run.iterations + failed.iterations, run.timings,
                    f"{prefix}bisection on tf to {BISECTION_TOLERANCE:g} (free-time polish: {failed.status})")
    run.add(stats)
    return _Run(w[:-1], best.tf * w[-1], objective, stats, run.iterations, run.timings,
                f"{prefix}bisection on tf, polished")


def _timings(stats: dict) -> dict[str, float]:
    """IPOPT's wall seconds per callback."""
    return {key[len("t_wall_"):]: float(value) for key, value in stats.items() if key.startswith("t_wall_nlp")}
