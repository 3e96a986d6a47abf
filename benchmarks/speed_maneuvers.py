"""Speed of the maneuver commands: rows of the one benchmark table (``benchmarks/speed.py``).

* minimum time, two-tank benchmark (``paper_two_tanks.toml`` at N = 3, dv = 0.05 m/s along x,
  |Fx| <= 10 N, the automatic end) at K = 100 and 200 intervals: the ``solve_maneuver`` call in a
  spawned child (the model build not timed), as ``benchmarks/ocp_solve.py`` measures it, with the
  minimum time and the CVODES re-simulated residual wall wave;
* ``ocp`` with default options on every bundled model, a dv (0.05 m/s along x in 20 s) and a slew
  (0.05 rad about y in 30 s), as ``benchmarks/ocp_models.py`` runs them: the whole command;
* ``shape --shaper zvd`` with default options (every mode excited at least 1 %) on every bundled
  model: the whole command (model, linearisation, design, CVODES re-simulation, files, figures).

Each row is measured in its own process, one after the other; wall seconds, with the command's
CPU seconds and the load average beside them (the machine is shared: wall time grows with the
load, CPU time much less). ``--quick``: the minimum-time rows and one model's ocp and shape.

    python benchmarks/speed_maneuvers.py [--quick] [--json FILE]
"""
from __future__ import annotations

import argparse
import os
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import ocp_models  # noqa: E402  (a sibling script)
import ocp_solve  # noqa: E402

from slosh_ocp.output.files import write_json  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: The issue's earlier minimum-time solves (s) and the target at K = 200.
EARLIER_MIN_TIME_S = {100: 27.5, 200: 170.0}
MIN_TIME_TARGET_S = 10.0
#: Whole-command targets (s): issue 16 (ocp, "under 30 s here") and "shape finishes in seconds".
OCP_TARGET_S, SHAPE_TARGET_S = 30.0, 10.0
#: What the issues measured before, per bundled model and maneuver, where they name it.
EARLIER_OCP = {(model, kind): "did not finish" for model, kind in (
    ("paper_two_tanks_h03.toml", "dv"), ("paper_two_tanks_h03.toml", "slew"), ("paper_two_tanks_h06.toml", "slew"),
    ("paper_layout_four_square.toml", "slew"))}
LIMIT_S = 300.0
QUICK_MODEL = "paper_two_tanks.toml"


def _load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


def _seconds(row: dict) -> str:
    cpu = "" if row.get("cpu_s") is None else f", CPU {row['cpu_s']:.1f} s"
    return f"{row['wall_s']:.1f} s ({_load()}{cpu})"


def min_time_rows() -> list[dict]:
    """The two-tank minimum-time benchmark at K = 100 and 200."""
    rows = []
    for K, earlier in EARLIER_MIN_TIME_S.items():
        r = ocp_solve.run_one(K, None, LIMIT_S)
        what = f"ocp min-time, two tanks N = 3, dv 0.05 m/s, K = {K}"
        if not r.get("ok"):
            rows.append({"what": what, "measured": r["status"], "reference": f"earlier {earlier:g} s", "ratio": None,
                         "target": f"< {MIN_TIME_TARGET_S:g} s", "met": False})
            continue
        wave = r.get("residual_wave_max_m")
        what += f": tf {r['tf']:.4f} s, {r['iterations']} IPOPT iterations, re-simulated wave {wave:.1e} m"
        seconds = r["solve_time_s"]
        measured = f"{seconds:.2f} s ({_load()}, CPU {r['solve_cpu_s']:.2f} s)"
        rows.append({"what": what, "measured": measured, "reference": f"earlier {earlier:g} s",
                     "ratio": seconds / earlier, "target": f"< {MIN_TIME_TARGET_S:g} s",
                     "met": seconds < MIN_TIME_TARGET_S})
    return rows


def ocp_rows(configs: list[pathlib.Path]) -> list[dict]:
    """``ocp`` with default options, a dv and a slew, on each model."""
    rows = []
    for config in configs:
        for kind in ocp_models.MANEUVERS:
            r = ocp_models.run_one(config, kind, LIMIT_S)
            ok = r["exit"] == 0
            what = f"ocp {kind} (default options), {config.stem}"
            what += (f": {r['end']} end, {r['iterations']} iterations, wave {r['residual_wave_m']:.1e} m" if ok
                     else f": {r['status']}")
            rows.append({"what": what, "measured": _seconds(r),
                         "reference": f"earlier {EARLIER_OCP.get((config.name, kind), 'succeeded')}", "ratio": None,
                         "target": f"< {OCP_TARGET_S:g} s", "met": ok and r["wall_s"] < OCP_TARGET_S})
    return rows


def shape_rows(configs: list[pathlib.Path]) -> list[dict]:
    """``shape --shaper zvd`` with default options on each model."""
    rows = []
    for config in configs:
        r = ocp_models.run_command(["shape", str(config), "--shaper", "zvd"], LIMIT_S)
        ok = r["exit"] == 0
        doc = r.get("doc", {})
        what = f"shape --shaper zvd (default modes), {config.stem}"
        what += (f": {len(doc['impulses']['times_s'])} impulses at {len(doc['design_frequencies_hz'])} design "
                 f"frequencies, wave {doc['residual_wave_max_m']:.1e} m" if ok else f": {r['status']}")
        rows.append({"what": what, "measured": _seconds(r), "reference": "earlier 131-262 s (under load)",
                     "ratio": None, "target": f"< {SHAPE_TARGET_S:g} s", "met": ok and r["wall_s"] < SHAPE_TARGET_S})
    return rows


def rows(quick: bool) -> list[dict]:
    """Every row of this topic (``quick``: the minimum-time rows and one model's commands)."""
    configs = sorted((ROOT / "models").glob("*.toml"))
    if quick:
        configs = [c for c in configs if c.name == QUICK_MODEL]
    return min_time_rows() + ocp_rows(configs) + shape_rows(configs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the minimum-time rows and one model's ocp and shape")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = ap.parse_args()
    print(f"{os.cpu_count()} cores; {_load()} at the start")
    table = rows(args.quick)
    for r in table:
        ratio = "" if r["ratio"] is None else f"{r['ratio']:.3f}"
        print(f"{'met ' if r['met'] else 'MISS'} {r['measured']:>34} {r['target']:>8} {ratio:>6}  {r['what']} "
              f"[{r['reference']}]", flush=True)
    print(f"{_load()} at the end")
    if args.json:
        write_json(args.json, {"rows": table})
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
