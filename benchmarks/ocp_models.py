"""`slosh-ocp ocp` with default options on every bundled model: a velocity change and a slew.

For each ``models/*.toml``: ``ocp CFG --maneuver dv --amount 0.05 --axis x --tf 20`` and
``ocp CFG --maneuver slew --amount 0.05 --axis y --tf 30`` (|F| <= 10 N, |M| <= 10 N m, the
automatic end condition, the default mesh), each as its own ``python -m slosh_ocp.cli`` process
as a user runs it. Per run: exit code, the end used, IPOPT status and iterations, the solve time
the command reports (guess, transcription and IPOPT), the wall time of the whole command (model
build, solve, CVODES re-simulation, files), and the re-simulated residual wall wave.

The wall time depends on what else runs; the CPU time of the command much less.

Target: every run succeeds, each whole command under 30 s on this machine.

    python benchmarks/ocp_models.py [--limit 300] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

from slosh_ocp.output.files import write_json

ROOT = pathlib.Path(__file__).resolve().parents[1]
MANEUVERS = {"dv": ("--maneuver", "dv", "--amount", "0.05", "--axis", "x", "--tf", "20"),
             "slew": ("--maneuver", "slew", "--amount", "0.05", "--axis", "y", "--tf", "30")}
TARGET_S, LIMIT_S = 30.0, 300.0


def _children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_command(args: list[str], limit: float) -> dict:
    """``python -m slosh_ocp.cli ARGS --json --out TMP`` in its own process: exit code, wall and CPU
    seconds, the printed JSON document (``doc``) or the last line of the error (``status``)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "slosh_ocp.cli", *args, "--json", "--out", str(pathlib.Path(tmp) / "out")]
        start, cpu = time.perf_counter(), _children_cpu()
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=limit, cwd=ROOT)
        except subprocess.TimeoutExpired:
            return {"exit": None, "wall_s": time.perf_counter() - start, "cpu_s": None, "status": "over limit"}
        row = {"exit": done.returncode, "wall_s": time.perf_counter() - start, "cpu_s": _children_cpu() - cpu}
        if done.returncode != 0:
            return dict(row, status=done.stderr.strip().splitlines()[-1][:60] if done.stderr else "failed")
        return dict(row, doc=json.loads(done.stdout))


def run_one(config: pathlib.Path, kind: str, limit: float) -> dict:
    """One ``ocp`` command in its own process; its summary and wall time."""
    row: dict = {"model": config.name, "maneuver": kind}
    done = run_command(["ocp", str(config), *MANEUVERS[kind], "--quiet"], limit)
    doc = done.pop("doc", None)
    if doc is None:
        return dict(row, **done)
    solver = doc["solver"]
    return dict(row, **done, status=solver["status"], iterations=solver["iterations"], solve_s=solver["seconds"],
                end=doc["end"], residual_wave_m=doc["residual_wave_max_m"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limit", type=float, default=LIMIT_S, help="wall-clock limit per command, s")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = ap.parse_args()
    header = (f"{'model':<28} {'maneuver':>8} {'exit':>4} {'end':>10} {'status':>16} {'iter':>5} {'solve s':>8} "
              f"{'wall s':>7} {'CPU s':>7} {'wave m':>9}")
    print(header)
    print("-" * len(header))
    rows = []
    for config in sorted((ROOT / "models").glob("*.toml")):
        for kind in MANEUVERS:
            r = run_one(config, kind, args.limit)
            rows.append(r)
            ok = r["exit"] == 0
            solve = f"{r['solve_s']:.2f}" if ok else ""
            wave = f"{r['residual_wave_m']:.1e}" if ok else ""
            cpu = "" if r["cpu_s"] is None else f"{r['cpu_s']:.2f}"
            code = "-" if r["exit"] is None else str(r["exit"])
            print(f"{r['model']:<28} {kind:>8} {code:>4} {r.get('end', ''):>10} {r['status'][:16]:>16} "
                  f"{r.get('iterations', ''):>5} {solve:>8} {r['wall_s']:>7.2f} {cpu:>7} {wave:>9}", flush=True)
    worst = max(r["wall_s"] for r in rows)
    passed = all(r["exit"] == 0 for r in rows) and worst < TARGET_S
    print(f"\ntarget: every run succeeds, each under {TARGET_S:g} s wall: slowest {worst:.1f} s -> "
          f"{'PASS' if passed else 'MISS'} (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores: "
          "wall time grows with the load, CPU time much less)")
    if args.json:
        write_json(args.json, {"maneuvers": {k: list(v) for k, v in MANEUVERS.items()}, "rows": rows,
                               "target_s": TARGET_S, "pass": passed})
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
