"""Optimal maneuvers by direct collocation (Hermite–Simpson, IPOPT).

The transcription (:mod:`slosh_ocp.design.collocation`) is separated Hermite–Simpson on the
implicit equations of motion, with exact per-point derivatives. The driven input (a force for a
velocity change, a torque for a slew) is piecewise linear between the nodes: exactly what the CSV
driver and the re-simulation use, and what Hermite–Simpson integrates to fourth order.

Problems (``problem``): ``dv`` (velocity change along a body axis, |F| <= Fmax) and ``slew``
(rest-to-rest rotation about a body axis, |M| <= Mmax), with a fixed or a free final time and an
optional bound on the input rate. The cost is a weighted sum the user chooses (:class:`Objective`):
maneuver time, control effort and the slosh energy left at the end. The end is slosh-free (every
slosh state zero), reachable (the slosh the input reaches at first order zero, the second-order
rest left to the energy weight) or free (all of it left so). A velocity change is met in the whole
vehicle's momentum (body and liquid): the velocity of its mass centre. Defaults: effort for a fixed
final time; time plus a 1e-4 effort regularisation for minimum time.

Initial point (``guess``): the minimum-energy input of the model linearised about rest
(controllability Gramian), aimed twice at the nonlinear model's end state, so IPOPT starts next to
the answer; a ZVD-shaped driver at half the bound if that input exceeds the bound. Minimum time
starts from the global minimum time and input of the model linearised about rest (``linearised``,
LPs), else (``min_time``) from the fixed-time solution at the shaped driver's duration. States and
accelerations are scaled by their magnitudes along the guess, the input by its bound, the final
time by the first horizon. One IPOPT solve is ``nlp``; the whole call is ``solve``.
"""
from ..collocation import Objective
from .problem import ENDS, KINDS, Channel, Maneuver, default_objective, intervals_needed
from .solve import OCPSolution, solve_maneuver

__all__ = ["ENDS", "KINDS", "Channel", "Maneuver", "Objective", "OCPSolution", "default_objective", "intervals_needed",
           "solve_maneuver"]
