"""Tank-fixed natural frequencies, slosh masses and mode records for a configured spacecraft."""
from __future__ import annotations

import math
from typing import Any

from .config import SpacecraftConfig, TankConfig
from .meniscus import build_surface
from .tank import TankModel


def tank_model(cfg: SpacecraftConfig, tank: TankConfig) -> TankModel:
    """Tank-fixed model of one configured tank."""
    liquid = cfg.liquid_of(tank)
    surface = build_surface(tank.meniscus, cfg.bond_number(tank), tank.contact_angle_deg, tank.beta)
    return TankModel(
        name=tank.name,
        radius_m=tank.radius_m,
        fill_depth_m=tank.fill_depth_m,
        density_kg_m3=liquid.density_kg_m3,
        surface_tension_n_m=liquid.surface_tension_n_m,
        g_m_s2=cfg.g_m_s2,
        surface=surface,
        modes=cfg.modes,
    )


def tank_models(cfg: SpacecraftConfig) -> list[TankModel]:
    """Tank-fixed models of every configured tank, in config order."""
    return [tank_model(cfg, tank) for tank in cfg.tanks]


def _frequency_records(omegas, masses=None) -> list[dict[str, Any]]:
    records = []
    for n, omega in enumerate(omegas, start=1):
        rec: dict[str, Any] = {"n": n, "omega_rad_s": float(omega), "freq_hz": float(omega) / (2 * math.pi)}
        if masses is not None:
            rec["slosh_mass_kg"] = float(masses[n - 1])
        records.append(rec)
    return records


def modes_report(cfg: SpacecraftConfig) -> dict[str, Any]:
    """The ``slosh-ocp modes --json`` document: per tank, both families, N entries ascending."""
    tanks = []
    for model in tank_models(cfg):
        bond = model.bond_number
        tanks.append(
            {
                "name": model.name,
                "meniscus": model.surface.kind,
                "bond_number": bond if math.isfinite(bond) else None,
                "beta": float(model.surface.wall_rise),
                "liquid_mass_kg": model.liquid_mass_kg,
                "lateral": _frequency_records(model.lateral.omega, model.slosh_masses_kg),
                "axisymmetric": _frequency_records(model.axisymmetric.omega),
            }
        )
    return {"config": cfg.source, "modes": cfg.modes, "tanks": tanks}


def format_modes_table(report: dict[str, Any]) -> str:
    """Readable text table of a modes report."""
    lines = []
    for tank in report["tanks"]:
        bo = "inf" if tank["bond_number"] is None else f"{tank['bond_number']:.1f}"
        lines.append(
            f"tank {tank['name']}: meniscus {tank['meniscus']}, Bo = {bo}, "
            f"wall rise beta = {tank['beta']:.4f} R, liquid mass = {tank['liquid_mass_kg']:.2f} kg"
        )
        lines.append(f"  {'n':>3}  {'lateral (m=1)':>14}  {'':>10}  {'slosh mass':>11}  {'axisym. (m=0)':>14}")
        lines.append(f"  {'':>3}  {'Hz':>14}  {'rad/s':>10}  {'kg':>11}  {'Hz':>14}")
        for lat, axi in zip(tank["lateral"], tank["axisymmetric"]):
            lines.append(
                f"  {lat['n']:>3}  {lat['freq_hz']:>14.6f}  {lat['omega_rad_s']:>10.5f}  "
                f"{lat['slosh_mass_kg']:>11.4f}  {axi['freq_hz']:>14.6f}"
            )
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
