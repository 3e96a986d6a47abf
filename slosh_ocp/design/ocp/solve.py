"""Optimal maneuvers: the whole solve, fixed or minimum time, with the symmetric states dropped."""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...errors import SolverError
from ...model.spacecraft import Spacecraft
from ...sim.drivers import Driver
from ..collocation import Idle, Mesh, Objective, Scales
from .guess import guess_driver, initial_point, minimum_energy_driver
from .min_time import shorten
from .nlp import Run, SolverSettings, collocate
from .problem import Maneuver, check_mesh, intervals_needed, resolve_end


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
    end: str  #: the end condition used (``auto`` resolved)
    end_reason: str  #: why that end


#: An idle set is accepted if, at the solution, the idle rows' scaled rates and residuals stay
#: below this (they are dropped from the NLP, so this is checked afterwards).
IDLE_CHECK = 1e-9


def _idle_motion(sc: Spacecraft, w: np.ndarray, mesh: Mesh, scales: Scales, man: Maneuver, idle: Idle) -> float:
    """Largest scaled rate of change (idle states) or equation residual (idle accelerations) at
    the solution's points: about zero if they are idle by symmetry, O(1) if not."""
    blocks = mesh.blocks(w)
    x, w_dot = blocks[:, :sc.nx] * scales.state, blocks[:, sc.nx:sc.nx + 6] * scales.accel
    u = np.zeros((mesh.points, 6))
    u[:, list(man.channels)] = man.bounds * blocks[:, sc.nx + 6:]
    xdot, residual = (np.array(m).T for m in sc.implicit_dynamics.map(mesh.points)(
        x.T, u.T, w_dot.T, sc.nominal_parameters))
    motion = np.abs(xdot[:, list(idle.states)]) / scales.state[list(idle.states)] if idle.states else np.zeros(1)
    force = np.abs(residual[:, list(idle.accels)]) / man.umax if idle.accels else np.zeros(1)
    return float(max(motion.max(), force.max()))


def solve_maneuver(sc: Spacecraft, man: Maneuver, intervals: int | None = None, max_iter: int = 500,
                   symmetry: bool = True, solver_options: dict | None = None,
                   progress: Callable[[dict], None] | None = None) -> OCPSolution:
    """Solve the maneuver; raises :class:`SolverError` with the solver status when it fails.

    ``solver_options``: IPOPT options ({name: value}) for every solve, overriding ours;
    ``progress``: called with a dict (stage, iteration, objective, constraint violation, seconds)
    after every IPOPT iteration, and with {stage, bracket_s: (low, high)} before each minimum-time
    bisection trial. An ``"auto"`` end is resolved by :func:`resolve_end` (reported in
    ``end`` and ``end_reason``).

    ``symmetry``: hold at zero, and drop from the NLP, the states and accelerations the guess
    leaves at zero by the layout's symmetry (checked at the solution, which is solved again in
    full if they moved). On the symmetric two-tank benchmark that is 18 of 48 states and 3 of 6
    accelerations, and it removes the structurally dependent end conditions on them.

    A fixed final time is solved from the minimum-energy input (or, above the bound, the shaped
    driver). A free final time starts from the fixed-time problem at the shaped driver's duration
    (least effort, the same end and energy price), then bisects on tf and polishes
    (:func:`shorten`), all on one mesh sized for that first horizon, which leaves the answer more
    intervals per period than the default.
    """
    start = time.perf_counter()
    settings = SolverSettings(dict(solver_options or {}), progress)
    if man.kind == "dv" and man.tf is not None:
        needed = sc.total_mass_kg * abs(man.amount)
        if man.umax * man.tf < needed:
            raise SolverError(
                f"the horizon is too short: the largest impulse Fmax * tf = {man.umax * man.tf:.6g} N s is below "
                f"the demanded (m0 + m_L) * dv = {needed:.6g} N s", "Infeasible (impulse bound)")
    shaped = guess_driver(sc, man)
    tf_ref = man.tf if man.tf is not None else shaped.end_time
    K = intervals or intervals_needed(sc, tf_ref)
    check_mesh(sc, man, tf_ref, K, intervals is not None)
    fixed = man if man.tf is not None else dataclasses.replace(
        man, tf=tf_ref, objective=Objective(effort=1.0, energy=man.weights.energy))
    near = minimum_energy_driver(sc, fixed, tf_ref, K)
    guess = "minimum-energy" if near is not None else "shaped"
    w0, scales, idle = initial_point(sc, fixed, near or shaped, tf_ref, K)
    mesh = Mesh(sc.nx, K, False, len(man.channels))
    end, reason = resolve_end(sc, man, tf_ref, mesh.blocks(w0)[:, :sc.nx] * scales.state)
    man, fixed = dataclasses.replace(man, end=end), dataclasses.replace(fixed, end=end)
    idle = idle if symmetry else Idle()
    reduced = bool(idle.states or idle.accels)
    try:
        run = _staged(sc, man, fixed, K, tf_ref, scales, idle, w0, max_iter, near is not None, settings)
        wrong = run.iterations if reduced and _idle_motion(sc, run.w, mesh, scales, man, idle) > IDLE_CHECK else None
    except SolverError as exc:  # a wrong idle set can make the reduced NLP infeasible
        if not reduced:
            raise
        wrong = exc.iterations
    if wrong is not None:  # not idle after all: solve all of it
        run = _staged(sc, man, fixed, K, tf_ref, scales, Idle(), w0, max_iter, near is not None, settings)
        run.iterations += wrong
    if man.tf is None:
        guess = f"{run.method}, from the fixed-time solution at {tf_ref:.4g} s (from {guess})"
    blocks = mesh.blocks(run.w)
    t = run.tf / K * np.arange(K + 1)
    values = np.zeros((K + 2, 6))
    values[:-1, list(man.channels)] = man.bounds * blocks[0::2, sc.nx + 6:]
    driver = Driver("optimal", np.append(t, t[-1]), values)  # drops to zero at tf
    return OCPSolution(driver, run.tf, run.objective, run.stats.get("return_status", "unknown"), run.iterations,
                       time.perf_counter() - start, K, t, (blocks[0::2, :sc.nx] * scales.state).T, guess, run.timings,
                       end, reason)


def _staged(sc: Spacecraft, man: Maneuver, fixed: Maneuver, K: int, tf_ref: float, scales: Scales, idle: Idle,
            w0: np.ndarray, max_iter: int, near: bool, settings: SolverSettings) -> Run:
    """The fixed-time solve; for a free final time, then the bisection and polish of
    :func:`shorten`."""
    stage = "a maneuver" if man.tf is not None else "the fixed-time start of the minimum-time maneuver"
    w, objective, stats = collocate(sc, fixed, K, tf_ref, scales, idle, w0, max_iter, near, stage, settings)
    run = Run(w, tf_ref, objective, stats, 0, {})
    run.add(stats)
    if man.tf is not None:
        return run
    return shorten(sc, man, fixed, K, scales, idle, run, max_iter, settings)
