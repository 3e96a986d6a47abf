"""The options of each sweep task: the flags of the command it runs, with the same defaults.

Kept apart from the tasks (light to import: the command line builds its flags from them); the
library checks the values when a case runs, or before the sweep when no option varies.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..checks import is_finite_number


@dataclass(frozen=True)
class Option:
    """A task option: its library name (the flag is ``--name`` with dashes), type, default, help."""

    name: str
    kind: type
    default: Any
    help: str
    choices: tuple[str, ...] = ()
    required: bool = False
    unit: str = ""
    flag_name: str = ""  #: the command's flag when it is not ``--name`` (``mode_selection`` is ``--modes``)
    const: Any = None  #: the value of the flag given without one (``--controller``: the config's table)

    @property
    def flag(self) -> str:
        return self.flag_name or "--" + self.name.replace("_", "-")

    def coerce(self, value: Any) -> Any:
        """``value`` as this option's type; ``ValueError`` saying what is allowed if it is not."""
        if value is None:
            return None
        if self.kind is bool:
            if isinstance(value, bool):
                return value
            raise ValueError("must be true or false")
        if self.kind is float:
            if is_finite_number(value):
                return float(value)
            raise ValueError("must be a finite number")
        if self.kind is int:
            if is_finite_number(value) and float(value).is_integer():
                return int(value)
            raise ValueError("must be a whole number")
        if not isinstance(value, str):
            raise ValueError("must be a word")
        if self.choices and value not in self.choices:
            raise ValueError(f"must be one of {', '.join(self.choices)}")
        return value


_DRIVER_OPTIONS = (
    Option("fmax", float, 10.0, "command level (N or N m), default 10", unit="N or N m"),
    Option("pulse", float, 10.0, "command duration T (s), default 10", unit="s"),
    Option("ramp", float, 5.0, "linear-step ramp Tr (s), default 5", unit="s"),
    Option("axis", str, "x", "x, y, z (force) or mx, my, mz (torque), default x"),
)

_SHAPE_OPTIONS = (
    Option("shaper", str, None, "zv, zvd, zvdd, ei or ei2", required=True),
    Option("driver", str, "step", "step or linear-step (the command being shaped)"), *_DRIVER_OPTIONS,
    Option("mode_selection", str, "all", "all (every coupled lateral mode the command excites, default) or first",
           flag_name="--modes"),
    Option("design", str, "case", "design on each case's model (case) or on the base model (nominal: a robustness "
                                  "map)", ("case", "nominal")),
)
_OCP_OPTIONS = (
    Option("maneuver", str, None, "dv (velocity change) or slew (rest-to-rest rotation)", required=True),
    Option("amount", float, None, "dv in m/s or slew angle in rad", required=True, unit="m/s or rad"),
    Option("axis", str, "x", "body axis x, y (z for dv)"),
    Option("fmax", float, 10.0, "bound on |F| (N) or |M| (N m), default 10", unit="N or N m"),
    Option("tf", float, None, "fixed final time (s): minimum control effort", unit="s"),
    Option("min_time", bool, False, "minimum final time"),
    Option("rate_max", float, None, "bound on the input rate (N/s or N m/s)", unit="N/s or N m/s"),
    Option("end", str, "slosh-free", "slosh-free, reachable or free"),
    Option("time_weight", float, None, "cost per second of maneuver time"),
    Option("effort_weight", float, None, "cost per unit of int (u/umax)^2 dt (s)"),
    Option("energy_weight", float, None, "cost per joule of slosh energy left (s/J)"),
    Option("intervals", int, None, "mesh intervals (default: 20 per shortest slosh period)"),
)

#: ``--controller`` without a value: each case's own ``[controller]`` table.
CONFIG_CONTROLLER = "config"
_CONTROLLER_HELP = ("each case's [controller] table (the flag alone, or \"config\"), a TOML file with one, or an "
                    "inline TOML table")

#: Each task's options.
OPTIONS: dict[str, tuple[Option, ...]] = {
    "modes": (),
    "simulate": (
        Option("driver", str, "step", '"step", "linear-step" or a CSV file (t, Fx, ..., Mz)'), *_DRIVER_OPTIONS,
        Option("duration", float, 100.0, "simulated time (s), default 100", unit="s"),
        Option("dt", float, 0.01, "RK4 step and output interval (s), default 0.01", unit="s"),
        Option("integrator", str, "rk4", "rk4 (default) or cvodes"),
        Option("controller", str, None, "a controller in the loop (default none): " + _CONTROLLER_HELP,
               const=CONFIG_CONTROLLER),
        Option("series_dt", float, 1.0, "keep each case's wave, attitude and rate as maxima over windows of this "
                                        "length (s), for percentile bands; 0: none; default 1", unit="s"),
    ),
    "linearize": (Option("count", int, 4, "coupled modes reported per case, default 4"),),
    "shape": _SHAPE_OPTIONS,
    "ocp": _OCP_OPTIONS,
    "margins": (Option("controller", str, CONFIG_CONTROLLER, "the controller (default config): " + _CONTROLLER_HELP,
                       const=CONFIG_CONTROLLER),),
}
