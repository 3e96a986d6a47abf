"""Spacecraft TOML files -> validated, frozen configuration objects.

Every problem is reported as a :class:`ConfigError` naming the file, the field path
(``spacecraft.mass``, ``environment.g``, ``model.modes``, ``liquids.<name>.density``,
``tanks[<0-based index>].radius``), the offending value and what is allowed.
"""
from __future__ import annotations

import math
import os
import sys
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

__all__ = [
    "MISSING",
    "MENISCUS_KINDS",
    "MAX_MODES",
    "ConfigError",
    "Liquid",
    "TankConfig",
    "SpacecraftConfig",
    "load_config",
    "parse_config",
]


class _Missing:
    """Type of :data:`MISSING`; its repr is what error messages show for an absent field."""

    def __repr__(self) -> str:
        return "<missing>"


MISSING: Any = _Missing()
"""The ``value`` of a :class:`ConfigError` raised for a required field that is absent."""

MENISCUS_KINDS = ("flat", "paper", "young-laplace")
MAX_MODES = 40

_ROOT_KEYS = ("spacecraft", "environment", "model", "liquids", "tanks")
_SPACECRAFT_KEYS = ("name", "mass", "inertia")
_ENVIRONMENT_KEYS = ("g",)
_MODEL_KEYS = ("modes",)
_LIQUID_KEYS = ("density", "surface_tension")
_TANK_KEYS = (
    "name",
    "radius",
    "fill_depth",
    "position",
    "liquid",
    "meniscus",
    "contact_angle_deg",
    "beta",
    "damping_ratio",
)


class ConfigError(ValueError):
    """An invalid spacecraft file: ``{source}: {field} = {value!r}: {allowed}``."""

    def __init__(self, source: str, field: str, value: Any, allowed: str) -> None:
        self.source = source
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{source}: {field} = {value!r}: {allowed}")


@dataclass(frozen=True)
class Liquid:
    """A propellant: density (kg/m^3) and surface tension (N/m)."""

    name: str
    density_kg_m3: float
    surface_tension_n_m: float


@dataclass(frozen=True)
class TankConfig:
    """One cylindrical tank.

    ``radius_m`` (m); ``fill_depth_m`` (m, static surface centre to bottom); ``position_m`` (m,
    static surface centre in body axes); ``liquid`` names a :class:`Liquid`; ``meniscus`` is one
    of :data:`MENISCUS_KINDS`; ``contact_angle_deg`` (degrees); ``beta`` (wall rise / radius,
    only for ``"paper"``, ``None`` = fitted); ``damping_ratio`` (dimensionless).
    """

    name: str
    radius_m: float
    fill_depth_m: float
    position_m: tuple[float, float, float]
    liquid: str
    meniscus: str
    contact_angle_deg: float
    beta: float | None
    damping_ratio: float


Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


@dataclass(frozen=True)
class SpacecraftConfig:
    """A validated spacecraft file.

    ``mass_kg`` (kg, main body without liquid); ``inertia_kg_m2`` (kg m^2, full symmetric 3x3
    matrix); ``g_m_s2`` (m/s^2, apparent axial acceleration along +z); ``modes`` (radial terms
    per circumferential family); ``source`` is the file the data came from.
    """

    name: str
    mass_kg: float
    inertia_kg_m2: Matrix3
    g_m_s2: float
    modes: int
    liquids: dict[str, Liquid]
    tanks: tuple[TankConfig, ...]
    source: str

    def liquid_of(self, tank: TankConfig) -> Liquid:
        """The liquid filling ``tank``."""
        return self.liquids[tank.liquid]

    def bond_number(self, tank: TankConfig) -> float:
        """Bo = rho g radius^2 / sigma of ``tank`` (dimensionless; ``math.inf`` if sigma = 0)."""
        liquid = self.liquid_of(tank)
        if liquid.surface_tension_n_m == 0.0:
            return math.inf
        return liquid.density_kg_m3 * self.g_m_s2 * tank.radius_m * tank.radius_m / liquid.surface_tension_n_m


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class _Table:
    """A TOML table being read, with its field path, for error reporting."""

    def __init__(self, data: Any, path: str, source: str, keys: tuple[str, ...] | None, what: str) -> None:
        if not isinstance(data, dict):
            raise ConfigError(source, path, data, f"must be a table ({what})")
        if keys is not None:
            for key in data:
                if key not in keys:
                    raise ConfigError(
                        source, f"{path}.{key}", data[key], f"unknown key; allowed keys: {', '.join(keys)}"
                    )
        self.data = data
        self.path = path
        self.source = source

    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, field: str, value: Any, allowed: str) -> ConfigError:
        return ConfigError(self.source, field, value, allowed)

    def required(self, key: str, desc: str) -> Any:
        """The value at ``key``; a missing-field error describing ``desc`` if absent."""
        if key not in self.data:
            raise self.error(self.field(key), MISSING, f"required: {desc}")
        return self.data[key]

    def table(self, key: str, keys: tuple[str, ...] | None, what: str) -> _Table:
        return _Table(self.required(key, f"a [{self.field(key)}] table ({what})"), self.field(key), self.source, keys, what)

    def check_number(self, value: Any, field: str, desc: str, ok: Callable[[float], bool]) -> float:
        """``value`` as a float; it must be a finite number (bool excluded) satisfying ``ok``."""
        if not _is_number(value):
            raise self.error(field, value, f"must be {desc}, not {type(value).__name__}")
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not (math.isfinite(number) and ok(number)):
            raise self.error(field, value, f"must be {desc}")
        return number

    def number(self, key: str, desc: str, ok: Callable[[float], bool], default: Any = MISSING) -> Any:
        """A finite number at ``key`` satisfying ``ok``; ``default`` (if given) when absent."""
        if key not in self.data and default is not MISSING:
            return default
        return self.check_number(self.required(key, desc), self.field(key), desc, ok)

    def string(self, key: str, desc: str, choices: tuple[str, ...] | None = None, default: Any = MISSING) -> str:
        """A non-blank string at ``key``, one of ``choices`` if given; ``default`` when absent."""
        if key not in self.data and default is not MISSING:
            return default
        value = self.required(key, desc)
        if not isinstance(value, str):
            raise self.error(self.field(key), value, f"must be {desc}, not {type(value).__name__}")
        if not value.strip() or (choices is not None and value not in choices):
            raise self.error(self.field(key), value, f"must be {desc}")
        return value


def _quoted(names: Any) -> str:
    return ", ".join(f'"{name}"' for name in names)


def _inertia(sc: _Table) -> Matrix3:
    """``spacecraft.inertia``: 3 principal moments (diagonal) or a symmetric positive definite 3x3 table."""
    desc = "3 principal moments [Jxx, Jyy, Jzz] > 0 or a symmetric positive definite 3x3 table (kg m^2)"
    value = sc.required("inertia", desc)
    field = sc.field("inertia")
    if not isinstance(value, list) or len(value) != 3:
        raise sc.error(field, value, f"must be {desc}")
    if all(isinstance(row, list) for row in value):
        if any(len(row) != 3 for row in value):
            raise sc.error(field, value, f"must be {desc}")
        m = [
            [sc.check_number(x, f"{field}[{i}][{j}]", "a finite number (kg m^2)", lambda x: True) for j, x in enumerate(row)]
            for i, row in enumerate(value)
        ]
    else:
        diagonal = [sc.check_number(x, f"{field}[{i}]", "a finite number > 0 (kg m^2)", lambda x: x > 0) for i, x in enumerate(value)]
        m = [[diagonal[i] if i == j else 0.0 for j in range(3)] for i in range(3)]
    scaled = np.array(m) / max(abs(x) for row in m for x in row)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        if abs(scaled[i, j] - scaled[j, i]) > 1e-9:
            raise sc.error(field, value, f"must be symmetric: [{i}][{j}] = {m[i][j]!r} but [{j}][{i}] = {m[j][i]!r} (kg m^2)")
    eigenvalues = np.linalg.eigvalsh(scaled)
    if eigenvalues[0] <= 1e-12:
        raise sc.error(field, value, f"must be {desc}; this matrix is not positive definite")
    return tuple(tuple(m[min(i, j)][max(i, j)] for j in range(3)) for i in range(3))  # type: ignore[return-value]


def _liquids(root: _Table) -> dict[str, Liquid]:
    table = root.table("liquids", None, "one [liquids.NAME] table per liquid")
    if not table.data:
        raise root.error("liquids", table.data, "at least one [liquids.NAME] table is required")
    liquids = {}
    for name, data in table.data.items():
        t = _Table(data, f"liquids.{name}", root.source, _LIQUID_KEYS, "density and surface_tension")
        liquids[name] = Liquid(
            name=name,
            density_kg_m3=t.number("density", "a finite number > 0 (kg/m^3)", lambda x: x > 0),
            surface_tension_n_m=t.number("surface_tension", "a finite number >= 0 (N/m)", lambda x: x >= 0),
        )
    return liquids


def _position(t: _Table) -> tuple[float, float, float]:
    desc = "3 finite numbers [x, y, z] (m, static surface centre in body axes)"
    value = t.required("position", desc)
    if not isinstance(value, list) or len(value) != 3:
        raise t.error(t.field("position"), value, f"must be {desc}")
    x, y, z = (t.check_number(v, f"{t.field('position')}[{i}]", "a finite number (m)", lambda v: True) for i, v in enumerate(value))
    return (x, y, z)


def _tank(t: _Table, liquids: dict[str, Liquid]) -> TankConfig:
    liquid = t.string("liquid", f"the name of a [liquids.X] table; known liquids: {_quoted(liquids)}", tuple(liquids))
    sigma = liquids[liquid].surface_tension_n_m
    meniscus = t.string(
        "meniscus", f"one of {_quoted(MENISCUS_KINDS)}", MENISCUS_KINDS, "young-laplace" if sigma > 0 else "flat"
    )
    beta = t.number("beta", "a finite number >= 0 (wall rise / radius)", lambda x: x >= 0, None)
    if beta is not None and meniscus != "paper":
        raise t.error(t.field("beta"), t.data["beta"], f'only used with meniscus = "paper" (this tank has meniscus = "{meniscus}")')
    return TankConfig(
        name=t.string("name", "a non-empty string, unique among tanks"),
        radius_m=t.number("radius", "a finite number > 0 (m)", lambda x: x > 0),
        fill_depth_m=t.number("fill_depth", "a finite number > 0 (m, static surface centre to bottom)", lambda x: x > 0),
        position_m=_position(t),
        liquid=liquid,
        meniscus=meniscus,
        contact_angle_deg=t.number("contact_angle_deg", "a finite number with 0 <= contact_angle_deg < 90 (degrees)", lambda x: 0 <= x < 90, 0.0),
        beta=beta,
        damping_ratio=t.number("damping_ratio", "a finite number with 0 <= damping_ratio < 1", lambda x: 0 <= x < 1, 0.0),
    )


def _tanks(root: _Table, liquids: dict[str, Liquid]) -> tuple[TankConfig, ...]:
    value = root.required("tanks", "at least one [[tanks]] table")
    if not isinstance(value, list) or not value:
        raise root.error("tanks", value, "must be an array of at least one [[tanks]] table")
    tanks: list[TankConfig] = []
    for i, data in enumerate(value):
        tank = _tank(_Table(data, f"tanks[{i}]", root.source, _TANK_KEYS, "a [[tanks]] entry"), liquids)
        for j, other in enumerate(tanks):
            if other.name == tank.name:
                raise root.error(f"tanks[{i}].name", tank.name, f"must be unique among tanks; already used by tanks[{j}]")
        tanks.append(tank)
    return tuple(tanks)


def _check_bond(cfg: SpacecraftConfig) -> None:
    """Young–Laplace and fitted-beta menisci need a finite Bond number."""
    for i, tank in enumerate(cfg.tanks):
        needs_bond = tank.meniscus == "young-laplace" or (tank.meniscus == "paper" and tank.beta is None)
        if needs_bond and not math.isfinite(cfg.bond_number(tank)):
            liquid = cfg.liquid_of(tank)
            raise ConfigError(
                cfg.source,
                f"tanks[{i}].meniscus",
                tank.meniscus,
                f"the Bond number density*g*radius^2/surface_tension is infinite (liquid \"{liquid.name}\" has "
                f"surface_tension = {liquid.surface_tension_n_m!r} N/m); use meniscus = \"flat\" "
                f"(or \"paper\" with an explicit beta)",
            )


def _check_representable(cfg: SpacecraftConfig) -> None:
    """Ask the physics hook whether each tank's meniscus, and ``cfg.modes`` terms on it, can be modelled."""
    try:
        from slosh_ocp.meniscus import build_surface
        from slosh_ocp.tank import representable_modes
    except ImportError as exc:  # physics modules not available: field checks only
        warnings.warn(f"{cfg.source}: meniscus representability not checked ({exc})", RuntimeWarning, stacklevel=3)
        return
    limits = []
    for i, tank in enumerate(cfg.tanks):
        try:
            surface = build_surface(tank.meniscus, cfg.bond_number(tank), tank.contact_angle_deg, tank.beta)
        except ValueError as exc:
            raise ConfigError(cfg.source, f"tanks[{i}].meniscus", tank.meniscus, f"the model cannot represent this meniscus: {exc}") from exc
        try:
            n_max = representable_modes(surface, tank.fill_depth_m / tank.radius_m)
        except ValueError as exc:
            raise ConfigError(cfg.source, f"tanks[{i}].fill_depth", tank.fill_depth_m, f"the model cannot represent this tank: {exc}") from exc
        limits.append((n_max, i, surface.wall_rise))
    n_max, i, wall_rise = min(limits)
    if cfg.modes > n_max:
        tank = cfg.tanks[i]
        raise ConfigError(
            cfg.source,
            "model.modes",
            cfg.modes,
            f"tank \"{tank.name}\" (tanks[{i}]) with wall rise {wall_rise:.4g} radii "
            f"({wall_rise * tank.radius_m:.4g} m) supports at most N = {n_max}; use modes <= {n_max}",
        )


def parse_config(data: dict, source: str = "<config>") -> SpacecraftConfig:
    """Validate a parsed TOML document; raises :class:`ConfigError` on the first problem found."""
    root = _Table(data, "", source, _ROOT_KEYS, "a spacecraft file")
    sc = root.table("spacecraft", _SPACECRAFT_KEYS, "name, mass, inertia")
    env = root.table("environment", _ENVIRONMENT_KEYS, "g")
    model = root.table("model", _MODEL_KEYS, "modes")
    name = sc.string("name", "a non-empty string")
    mass = sc.number("mass", "a finite number > 0 (kg, main body without liquid)", lambda x: x > 0)
    inertia = _inertia(sc)
    g = env.number("g", "a finite number > 0 (m/s^2, apparent axial acceleration along +z)", lambda x: x > 0)
    modes_desc = f"an integer from 1 to {MAX_MODES} (radial terms per circumferential family)"
    modes = model.required("modes", modes_desc)
    if not isinstance(modes, int) or isinstance(modes, bool):
        raise model.error("model.modes", modes, f"must be {modes_desc}, not {type(modes).__name__}")
    if not 1 <= modes <= MAX_MODES:
        raise model.error("model.modes", modes, f"must be {modes_desc}")
    liquids = _liquids(root)
    cfg = SpacecraftConfig(
        name=name,
        mass_kg=mass,
        inertia_kg_m2=inertia,
        g_m_s2=g,
        modes=modes,
        liquids=liquids,
        tanks=_tanks(root, liquids),
        source=source,
    )
    _check_bond(cfg)
    _check_representable(cfg)
    return cfg


def load_config(path: str | os.PathLike) -> SpacecraftConfig:
    """Read and validate a spacecraft TOML file."""
    source = os.fspath(path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise ConfigError(source, "<file>", source, f"cannot read file: {exc.strerror or exc}") from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(source, "<file>", source, f"invalid TOML: {exc}") from exc
    return parse_config(data, source)
