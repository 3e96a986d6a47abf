"""``slosh-ocp <command>``: thin argument parsing over the library."""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import pathlib

import numpy as np

from .codegen import CodegenError
from .ocp import OCPError
from .config import ConfigError, load_config
from .drivers import AXES, DriverError, build_driver
from .meniscus import YoungLaplaceError
from .modes import format_modes_table, modes_report
from .simulate import SimulationError
from .tank import TankModelError

EXIT_USAGE = 2
EXIT_BUILD = 3  # the compiler or the optimiser failed


class OptionError(ValueError):
    """A bad command-line value: names the option, the value and what is allowed."""

    def __init__(self, option: str, value: object, allowed: str) -> None:
        super().__init__(f"{option} = {value!r}: {allowed}")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="slosh-ocp",
        description="Low-gravity multi-tank propellant slosh coupled to spacecraft dynamics.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    modes = sub.add_parser("modes", help="tank-fixed natural frequencies and slosh masses")
    modes.add_argument("config", help="spacecraft TOML file")
    modes.add_argument("--json", action="store_true", help="print a JSON document instead of a table")
    lin = sub.add_parser("linearize", help="exact linear model (A, B, C, D) and the coupled modal table")
    lin.add_argument("config", help="spacecraft TOML file")
    lin.add_argument("--json", action="store_true", help="print the JSON document (names, A, B, C, D, modes)")
    lin.add_argument("--out", help="also write linear.json, modes.csv and eigenvalues.png into this folder")
    lin.add_argument("--state", metavar="FILE.json", help='operating state {"state name": value} (default: rest)')
    lin.set_defaults(disturb=[])
    bode = sub.add_parser("bode", help="frequency response from one input to one output, slosh modes marked")
    bode.add_argument("config", help="spacecraft TOML file")
    bode.add_argument("--input", default="Fx", help="Fx, Fy, Fz, Mx, My or Mz (default Fx)")
    bode.add_argument("--output", required=True, help="an output name, e.g. wave_<tank>_x, Fx_<tank>, pitch, wy")
    bode.add_argument("--wmin", type=float, default=0.01, help="lowest frequency (rad/s), default 0.01")
    bode.add_argument("--wmax", type=float, default=10.0, help="highest frequency (rad/s), default 10")
    bode.add_argument("--points", type=int, default=2000, help="log-spaced frequencies, default 2000")
    bode.add_argument("--out", required=True, help="output folder (bode.csv, bode.json, bode.png)")
    bode.add_argument("--json", action="store_true", help="print bode.json to standard output")
    emm = sub.add_parser("emm", help="equivalent spring-mass model of every tank")
    emm.add_argument("config", help="spacecraft TOML file")
    emm.add_argument("--json", action="store_true", help="print the JSON document")
    emm.add_argument("--basilisk", metavar="FILE", help="also write Basilisk linearSpringMassDamper parameters (JSON)")
    cg = sub.add_parser("codegen", help="generate C (dynamics, outputs, Jacobians, RK4, harness)")
    cg.add_argument("config", help="spacecraft TOML file")
    cg.add_argument("--out", required=True, help="output folder for the C sources, Makefile and README")
    cg.add_argument("--steps", type=int, default=100, help="steps of the generated n-step propagator, default 100")
    cg.add_argument("--build", action="store_true", help="compile with cc into a shared library and load it back")
    cg.add_argument("--json", action="store_true", help="print what was generated (and built) as JSON")
    shp = sub.add_parser("shape", help="input-shaped step or linear-step from the modal table, re-simulated")
    shp.add_argument("config", help="spacecraft TOML file")
    shp.add_argument("--shaper", required=True, help="zv, zvd, zvdd, ei or ei2")
    shp.add_argument("--driver", default="step", help="step or linear-step (the command being shaped)")
    shp.add_argument("--fmax", type=float, default=10.0, help="command level (N or N m), default 10")
    shp.add_argument("--pulse", type=float, default=10.0, help="command duration T (s), default 10")
    shp.add_argument("--ramp", type=float, default=5.0, help="linear-step ramp Tr (s), default 5")
    shp.add_argument("--axis", default="x", help="x, y, z, mx, my, mz (default x)")
    shp.add_argument("--modes", default="all", choices=("first", "all"),
                     help="shape for every coupled lateral mode along the axis (convolved, default) or the first")
    shp.add_argument("--out", required=True, help="output folder (driver.csv, timeseries.csv, summary.json, plots)")
    shp.add_argument("--json", action="store_true", help="print summary.json")
    ocp = sub.add_parser("ocp", help="optimal maneuver by direct collocation (IPOPT), re-simulated")
    ocp.add_argument("config", help="spacecraft TOML file")
    ocp.add_argument("--maneuver", required=True, help="dv (velocity change) or slew (rest-to-rest rotation)")
    ocp.add_argument("--amount", type=float, required=True, help="dv in m/s or slew angle in rad")
    ocp.add_argument("--axis", default="x", help="body axis x, y (z for dv)")
    ocp.add_argument("--fmax", type=float, default=10.0, help="bound on |F| (N) or |M| (N m), default 10")
    horizon = ocp.add_mutually_exclusive_group(required=True)
    horizon.add_argument("--tf", type=float, help="fixed final time (s): minimum control effort")
    horizon.add_argument("--min-time", action="store_true", help="minimum final time")
    ocp.add_argument("--rate-max", type=float, help="bound on the input rate (N/s or N m/s)")
    ocp.add_argument("--end", default="slosh-free",
                     help="slosh-free (every slosh state zero, default), reachable (the slosh the input reaches at "
                          "first order zero; use when a layout off the force line makes slosh-free ill-posed) or "
                          "free (the slosh left is priced by --energy-weight)")
    ocp.add_argument("--time-weight", type=float, help="cost per second of maneuver time (default 1 with --min-time)")
    ocp.add_argument("--effort-weight", type=float,
                     help="cost per unit of int (u/umax)^2 dt, s (default 1 with --tf, 1e-4 with --min-time)")
    ocp.add_argument("--energy-weight", type=float, help="cost per joule of slosh energy left at the end, s/J (default 0)")
    ocp.add_argument("--intervals", type=int, help="mesh intervals (default: 10 per shortest slosh period)")
    ocp.add_argument("--out", required=True, help="output folder (driver.csv, timeseries.csv, summary.json, plots)")
    ocp.add_argument("--json", action="store_true", help="print summary.json")
    sim = sub.add_parser("simulate", help="simulate the coupled spacecraft under a force/torque driver")
    sim.add_argument("config", help="spacecraft TOML file")
    sim.add_argument("--driver", default="step", help='"step", "linear-step" or a CSV file (t, Fx, Fy, Fz, Mx, My, Mz)')
    sim.add_argument("--fmax", type=float, default=10.0, help="peak force (N) or torque (N m), default 10")
    sim.add_argument("--pulse", type=float, default=10.0, help="step duration T (s), default 10")
    sim.add_argument("--ramp", type=float, default=5.0, help="linear-step ramp time Tr (s), default 5")
    sim.add_argument("--axis", default="x", help="x, y, z (force) or mx, my, mz (torque), default x")
    sim.add_argument("--duration", type=float, default=100.0, help="simulated time (s), default 100")
    sim.add_argument("--dt", type=float, default=0.01, help="RK4 step and output interval (s), default 0.01")
    sim.add_argument("--integrator", default="rk4", choices=("rk4", "cvodes"), help="rk4 (default) or cvodes (reference)")
    sim.add_argument("--disturb", action="append", default=[], metavar="TANK:HEIGHT[:x|y]",
                     help="start with TANK's first lateral mode at this wall wave height (m); repeatable")
    sim.add_argument("--state", metavar="FILE.json", help='initial state as a JSON object {"state name": value}')
    sim.add_argument("--out", required=True, help="output folder (timeseries.csv, summary.json, PNG plots)")
    sim.add_argument("--json", action="store_true", help="print summary.json to standard output")
    return parser


def _as_float(value: int | float) -> float:
    """float(value), with integers beyond the float range as inf."""
    try:
        return float(value)
    except OverflowError:
        return float("inf")


def _check_out(path: str) -> None:
    """``--out`` must be a folder or not exist yet (checked before the work starts)."""
    out = pathlib.Path(path)
    if out.exists() and not out.is_dir():
        raise OptionError("--out", path, "must be a folder (or a path that does not exist yet), not a file")


def _initial_state(sc, args: argparse.Namespace) -> np.ndarray:
    """Rest, plus any ``--state`` file and ``--disturb`` slosh disturbances."""
    x0 = sc.rest_state()
    if args.state:
        try:
            data = json.loads(pathlib.Path(args.state).read_text())
        except (OSError, ValueError) as exc:
            raise OptionError("--state", args.state, f"cannot read a JSON object: {exc}") from None
        if not isinstance(data, dict):
            raise OptionError("--state", args.state, "must hold a JSON object of state names to numbers")
        for name, value in data.items():
            if name not in sc.state_names:
                raise OptionError("--state", name, f"unknown state; allowed: {', '.join(sc.state_names)}")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(_as_float(value)):
                raise OptionError(f"--state {name}", value, "must be a finite number")
            x0[sc.state_names.index(name)] = float(value)
    for item in args.disturb:
        parts = item.split(":")
        if len(parts) not in (2, 3) or parts[0] not in sc.tank_names or (len(parts) == 3 and parts[2] not in ("x", "y")):
            raise OptionError("--disturb", item, f"must be TANK:HEIGHT[:x|y] with TANK one of {', '.join(sc.tank_names)}")
        try:
            height = float(parts[1])
        except ValueError:
            raise OptionError("--disturb", item, "HEIGHT must be a number (m)") from None
        if not np.isfinite(height):
            raise OptionError("--disturb", item, "HEIGHT must be finite (m)")
        x0 += sc.disturbed_state(parts[0], height, parts[2] if len(parts) == 3 else "x")
    return x0


def _run_simulate(args: argparse.Namespace) -> int:
    from .results import summary, write_simulation
    from .simulate import simulate_cvodes, simulate_rk4, step_count
    from .spacecraft import Spacecraft

    if args.axis not in AXES:
        raise OptionError("--axis", args.axis, f"must be one of {', '.join(AXES)}")
    _check_out(args.out)
    driver = build_driver(args.driver, fmax=args.fmax, pulse=args.pulse, ramp=args.ramp, axis=args.axis)
    steps = step_count(args.duration, args.dt)
    cfg = load_config(args.config)
    sc = Spacecraft(cfg)
    x0 = _initial_state(sc, args)
    if args.integrator == "rk4":
        traj = simulate_rk4(sc, driver, args.duration, args.dt, x0)
    else:
        traj = simulate_cvodes(sc, driver, args.dt * np.arange(steps + 1), x0)
    settings = {"integrator": args.integrator, "duration_s": args.duration, "dt_s": args.dt,
                "driver": args.driver, "fmax": args.fmax, "pulse_s": args.pulse, "ramp_s": args.ramp,
                "axis": args.axis, "disturb": args.disturb, "state": args.state}
    doc = summary(traj, cfg, driver, settings)
    doc = write_simulation(args.out, traj, doc, f"{cfg.name}: {driver.name}")
    if args.json:
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"wrote {args.out}: timeseries.csv ({traj.t.size} rows), summary.json, figures "
              f"({traj.run_time_s:.2f} s integration)")
    return 0


def _print_json(doc) -> None:
    json.dump(doc, sys.stdout, indent=2)
    sys.stdout.write("\n")


def _linear(config: str, args: argparse.Namespace | None = None):
    """The spacecraft and its linearisation at rest, or at the ``--state`` of ``args``."""
    from .linear import linearize
    from .spacecraft import Spacecraft

    sc = Spacecraft(load_config(config))
    x0 = _initial_state(sc, args) if args is not None and getattr(args, "state", None) else None
    return sc, linearize(sc, x0)


def _run_modes(args: argparse.Namespace) -> int:
    from .analysis import coupled_modes, format_mode_table

    cfg = load_config(args.config)
    report = modes_report(cfg)
    sc, lin = _linear(args.config)
    report["coupled"] = coupled_modes(lin)
    if args.json:
        _print_json(report)
    else:
        sys.stdout.write(format_modes_table(report))
        sys.stdout.write("\ncoupled spacecraft (free-floating, linearised at rest):\n")
        sys.stdout.write(format_mode_table(report["coupled"]))
    return 0


def _run_linearize(args: argparse.Namespace) -> int:
    from .analysis import format_mode_table, linear_document
    from .io import write_folder
    from .plots import eigenvalue_figure

    if args.out:
        _check_out(args.out)
    sc, lin = _linear(args.config, args)
    doc = linear_document(sc, lin)
    if args.out:
        rows = ["freq_hz,omega_rad_s,damping_ratio,tank,family,direction,tank_fixed_n,tank_fixed_hz,shift,energy_share"]
        rows += [",".join(str(m[k]) for k in rows[0].split(",")) for m in doc["modes"]]
        write_folder(args.out, {"linear.json": doc, "modes.csv": "\n".join(rows) + "\n",
                                "eigenvalues.png": eigenvalue_figure(np.linalg.eigvals(lin.A), lin.modes, sc.config.name)})
    if args.json:
        _print_json(doc)
    else:
        print(f"{sc.config.name}: {len(doc['states'])} states, {len(doc['inputs'])} inputs, "
              f"{len(doc['outputs'])} outputs; rigid-body zero eigenvalues: {lin.rigid['eigenvalues']} "
              f"({lin.rigid['translation']} translation, {lin.rigid['rotation']} rotation), "
              f"gyroscopic body-mode pairs: {lin.rigid['gyroscopic']}")
        sys.stdout.write(format_mode_table(doc["modes"]))
    return 0


def _run_bode(args: argparse.Namespace) -> int:
    from .analysis import bode_csv, bode_document
    from .io import write_folder
    from .plots import bode_figure

    if not (np.isfinite(args.wmin) and np.isfinite(args.wmax) and 0 < args.wmin < args.wmax):
        raise OptionError("--wmin/--wmax", (args.wmin, args.wmax), "must be finite with 0 < wmin < wmax (rad/s)")
    if not 2 <= args.points <= 100000:
        raise OptionError("--points", args.points, "must be an integer from 2 to 100000")
    _check_out(args.out)
    sc, lin = _linear(args.config)
    if args.input not in lin.system.input_labels:
        raise OptionError("--input", args.input, f"must be one of {', '.join(lin.system.input_labels)}")
    if args.output not in lin.system.output_labels:
        raise OptionError("--output", args.output, f"must be one of {', '.join(lin.system.output_labels)}")
    omega = np.logspace(np.log10(args.wmin), np.log10(args.wmax), args.points)
    doc = bode_document(lin, args.input, args.output, omega)
    write_folder(args.out, {"bode.json": doc, "bode.csv": bode_csv(doc),
                            "bode.png": bode_figure(doc, f"{sc.config.name}: {args.input} -> {args.output}")})
    if args.json:
        _print_json(doc)
    else:
        print(f"wrote {args.out}: bode.csv, bode.json, bode.png; peak {doc['peak']['magnitude']:.4g} at "
              f"{doc['peak']['freq_hz']:.5f} Hz")
    return 0


def _run_codegen(args: argparse.Namespace) -> int:
    from . import codegen
    from .spacecraft import Spacecraft

    _check_out(args.out)
    if not 1 <= args.steps <= 100000:
        raise OptionError("--steps", args.steps, "must be an integer from 1 to 100000")
    sc = Spacecraft(load_config(args.config))
    gen = codegen.generate(sc, args.out, args.steps)
    doc = {
        "config": sc.config.source,
        "out": str(gen.out_dir),
        "files": gen.files,
        "harness": f"main_{gen.model}.c",
        "functions": {
            name: {"inputs": [f"{f.name_in(k)}[{f.size1_in(k)}x{f.size2_in(k)}]" for k in range(f.n_in())],
                   "outputs": [f"{f.name_out(k)}[{f.size1_out(k)}x{f.size2_out(k)}]" for k in range(f.n_out())],
                   "sz_w": int(f.sz_w()), "sz_iw": int(f.sz_iw())}
            for name, f in gen.functions.items()
        },
        "runtime_parameters": sc.parameter_names,
        "baked_in": "tank radii, fills, positions, liquids, menisci and g (modal matrices)",
    }
    if args.build:
        lib, loaded, seconds = codegen.build(gen)
        doc["build"] = {"library": str(lib), "compiler": codegen.compiler(), "flags": list(codegen.CFLAGS),
                        "seconds": seconds, "round_trip_max_rel": codegen.check_round_trip(gen, loaded)}
    if args.json:
        _print_json(doc)
    else:
        print(f"wrote {args.out}: {', '.join(gen.files)}")
        if args.build:
            b = doc["build"]
            print(f"built {b['library']} in {b['seconds']:.1f} s; generated vs CasADi max relative "
                  f"difference {b['round_trip_max_rel']:.2e}")
    return 0


def _finish_maneuver(args: argparse.Namespace, sc, driver, doc: dict, title: str) -> int:
    from .maneuver import verify, write_maneuver

    doc = write_maneuver(args.out, verify(sc, driver), driver, doc, title)
    if args.json:
        _print_json(doc)
    else:
        print(f"wrote {args.out}: maneuver {doc['maneuver_time_s']:.3f} s, residual wall wave "
              f"{doc['residual_wave_max_m']:.3e} m, residual slosh energy {doc['residual_slosh_energy_J']:.3e} J, "
              f"peak force {doc['peak_force_N']:.3g} N (re-simulated with CVODES)")
    return 0


def _run_shape(args: argparse.Namespace) -> int:
    from .linear import linearize
    from .shaping import SHAPERS, ShaperError, convolved
    from .spacecraft import Spacecraft

    if args.shaper not in SHAPERS:
        raise OptionError("--shaper", args.shaper, f"must be one of {', '.join(SHAPERS)}")
    if args.driver not in ("step", "linear-step"):
        raise OptionError("--driver", args.driver, "must be step or linear-step")
    if args.axis not in AXES:
        raise OptionError("--axis", args.axis, f"must be one of {', '.join(AXES)}")
    _check_out(args.out)
    command = build_driver(args.driver, fmax=args.fmax, pulse=args.pulse, ramp=args.ramp, axis=args.axis)
    sc = Spacecraft(load_config(args.config))
    direction = args.axis[-1]
    modes = [m for m in linearize(sc).modes if m.family == "lateral" and m.direction == direction] or \
        [m for m in linearize(sc).modes if m.family == "lateral"]
    chosen = modes[:1] if args.modes == "first" else modes
    try:
        shaper = convolved(SHAPERS[args.shaper], [(m.omega_rad_s, max(m.damping_ratio, 0.0)) for m in chosen])
    except ShaperError as exc:
        raise OptionError("--shaper", args.shaper, str(exc)) from None
    driver = shaper.apply(command)
    doc = {"config": sc.config.source, "shaper": args.shaper, "modes": args.modes,
           "shaped_modes_hz": [m.freq_hz for m in chosen],
           "impulses": {"times_s": shaper.times.tolist(), "amplitudes": shaper.amplitudes.tolist()},
           "command": command.name, "axis": args.axis}
    return _finish_maneuver(args, sc, driver, doc, f"{sc.config.name}: {args.shaper}-shaped {command.name}")


def _run_ocp(args: argparse.Namespace) -> int:
    from .ocp import Maneuver, default_objective, solve
    from .spacecraft import Spacecraft

    tf = None if args.min_time else args.tf
    given = {name: getattr(args, f"{name}_weight") for name in ("time", "effort", "energy")
             if getattr(args, f"{name}_weight") is not None}
    try:
        man = Maneuver(args.maneuver, args.axis, args.amount, args.fmax, tf, args.rate_max, args.end,
                       dataclasses.replace(default_objective(tf), **given))
    except ValueError as exc:
        raise OptionError("ocp", " ".join(f"{k}={v}" for k, v in (("maneuver", args.maneuver), ("axis", args.axis))),
                          str(exc)) from None
    if args.intervals is not None and not 2 <= args.intervals <= 5000:
        raise OptionError("--intervals", args.intervals, "must be an integer from 2 to 5000")
    _check_out(args.out)
    sc = Spacecraft(load_config(args.config))
    result = solve(sc, man, args.intervals)
    doc = {"config": sc.config.source, "maneuver": args.maneuver, "amount": args.amount, "axis": args.axis,
           "bound": args.fmax, "final_time": "minimum" if args.min_time else "fixed", "end": man.end,
           "objective_weights": dataclasses.asdict(man.weights),
           "solver": {"status": result.status, "iterations": result.iterations, "seconds": result.solve_time_s,
                      "intervals": result.intervals, "objective": result.objective, "tf_s": result.tf,
                      "initial_guess": result.guess}}
    return _finish_maneuver(args, sc, result.driver, doc, f"{sc.config.name}: optimal {args.maneuver}")


def _run_emm(args: argparse.Namespace) -> int:
    from .analysis import basilisk_document, emm_document
    from .io import write_json
    from .spacecraft import Spacecraft

    sc = Spacecraft(load_config(args.config))
    doc = emm_document(sc)
    if args.basilisk:
        if pathlib.Path(args.basilisk).is_dir():
            raise OptionError("--basilisk", args.basilisk, "must be a file path, not a folder")
        write_json(args.basilisk, basilisk_document(sc))
    if args.json:
        _print_json(doc)
    else:
        for tank in doc["tanks"]:
            z0 = tank["fixed_mass_position_m"][2]
            print(f"tank {tank['name']}: liquid {tank['liquid_mass_kg']:.3f} kg, fixed {tank['fixed_mass_kg']:.3f} kg "
                  f"at z = {z0:.4f} m, fixed inertia {tank['fixed_inertia_kg_m2'][0][0]:.4f} kg m^2")
            print(f"  {'n':>3} {'dir':>3} {'mass kg':>10} {'k N/m':>10} {'c N s/m':>10} {'z m':>8}")
            for m in tank["modes"]:
                print(f"  {m['n']:>3} {m['direction']:>3} {m['mass_kg']:>10.4f} {m['stiffness_N_m']:>10.4f} "
                      f"{m['damping_N_s_m']:>10.4g} {m['position_m'][2]:>8.4f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input)."""
    args = _parser().parse_args(argv)
    try:
        commands = {"modes": _run_modes, "simulate": _run_simulate, "linearize": _run_linearize,
                    "bode": _run_bode, "emm": _run_emm, "codegen": _run_codegen, "shape": _run_shape,
                    "ocp": _run_ocp}
        return commands[args.command](args)
    except (ConfigError, TankModelError, YoungLaplaceError, DriverError, OptionError, SimulationError) as exc:
        print(f"slosh-ocp: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (CodegenError, OCPError) as exc:
        status = f" (status {exc.status})" if isinstance(exc, OCPError) else ""
        print(f"slosh-ocp: error: {exc}{status}", file=sys.stderr)
        return EXIT_BUILD
    except OSError as exc:
        print(f"slosh-ocp: error: cannot write the results: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
