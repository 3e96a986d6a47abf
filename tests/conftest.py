"""Shared factories for tests: the paper's liquid and environment, tanks of any surface."""
from __future__ import annotations

import pathlib

import pytest

from slosh_ocp.meniscus import FlatSurface, StaticSurface
from slosh_ocp.tank import TankModel

REPO = pathlib.Path(__file__).resolve().parents[1]
MODELS = REPO / "models"

#: The paper's example (section 2): propellant and apparent gravity.
RHO = 860.0  # kg/m^3
SIGMA = 3.39e-2  # N/m
G = 9.8e-2  # m/s^2


def make_tank(
    radius: float = 0.6,
    depth: float = 0.694,
    modes: int = 4,
    surface: StaticSurface | None = None,
    sigma: float = SIGMA,
    g: float = G,
) -> TankModel:
    """A tank of the paper's liquid; flat surface unless one is given."""
    return TankModel("t", radius, depth, RHO, sigma, g, surface or FlatSurface(), modes)


@pytest.fixture
def models_dir() -> pathlib.Path:
    return MODELS


def tank_entry(name: str, radius: float, depth: float, position, meniscus: str = "young-laplace", **extra) -> dict:
    """One ``[[tanks]]`` table of the paper's propellant."""
    entry = {
        "name": name,
        "radius": radius,
        "fill_depth": depth,
        "position": [float(v) for v in position],
        "liquid": "propellant",
        "meniscus": meniscus,
        "contact_angle_deg": 0.0,
    }
    entry.update(extra)
    return entry


def spacecraft_document(tanks: list[dict], mass: float = 800.0, inertia=(1500.0, 1500.0, 1500.0),
                        modes: int = 5, sigma: float = SIGMA, g: float = G) -> dict:
    """A spacecraft TOML document (as a dict) with the paper's body, liquid and environment."""
    return {
        "spacecraft": {"name": "test", "mass": mass, "inertia": [v if isinstance(v, list) else float(v) for v in inertia]},
        "environment": {"g": g},
        "model": {"modes": modes},
        "liquids": {"propellant": {"density": RHO, "surface_tension": sigma}},
        "tanks": tanks,
    }


ONE_TANK_TOML = """
[spacecraft]
name = "t"
mass = 800.0
inertia = [1500.0, 1500.0, 1500.0]
[environment]
g = {g}
[model]
modes = {modes}
[liquids.prop]
density = 860.0
surface_tension = {sigma}
[[tanks]]
name = "a"
radius = 0.6
fill_depth = 0.694
position = [0.0, 0.0, 0.0]
liquid = "prop"
meniscus = "{meniscus}"
"""


def write_config(tmp_path, **kw) -> str:
    """A one-tank TOML file in ``tmp_path`` (fields of ONE_TANK_TOML overridable); returns its path."""
    values = dict(g=0.098, modes=4, sigma=0.0339, meniscus="young-laplace") | kw
    path = tmp_path / "sc.toml"
    path.write_text(ONE_TANK_TOML.format(**values))
    return str(path)
