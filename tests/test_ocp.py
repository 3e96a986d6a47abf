"""Optimal maneuvers (direct collocation) and shaped drivers, judged by CVODES re-simulation."""
from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from conftest import MODELS, spacecraft_document, tank_entry, write_config
from slosh_ocp.cli import main
from slosh_ocp.collocation import Objective, Scales, transcribe
from slosh_ocp.config import load_config, parse_config
from slosh_ocp.drivers import step
from slosh_ocp.linear import linearize
from slosh_ocp.maneuver import slosh_energy, slosh_energy_matrix, verify
from slosh_ocp.ocp import Maneuver, OCPError, reachable_rows, solve, terminal_condition
from slosh_ocp.shaping import zv, zvd
from slosh_ocp.spacecraft import Spacecraft


@pytest.fixture(scope="module")
def single():
    doc = spacecraft_document([tank_entry("c", 0.6, 0.694, [0, 0, 0], "flat")], modes=3)
    return (Spacecraft(parse_config(doc)),)


@pytest.fixture(scope="module")
def minimum_time(single):
    sc = single[0]
    return solve(sc, Maneuver("dv", "x", 0.05, 10.0, None))


def test_zv_shaped_step_leaves_almost_no_slosh(single):
    """Single flat tank, one mode: a ZV-shaped step leaves < 1e-6 of the unshaped step's slosh."""
    doc = spacecraft_document([tank_entry("c", 0.6, 0.694, [0, 0, 0], "flat")], modes=1, inertia=(1e9, 1e9, 1e9))
    sc = Spacecraft(parse_config(doc))
    mode = [m for m in linearize(sc).modes if m.family == "lateral" and m.direction == "x"][0]
    plain = verify(sc, step(10.0, 10.0, "x"))
    shaped = verify(sc, zv(mode.omega_rad_s).apply(step(10.0, 10.0, "x")))
    assert shaped.residual_wave_max_m < 1e-6 * plain.residual_wave_max_m


def test_optimal_dv_is_achieved_slosh_free_and_not_slower_than_zvd(single, minimum_time):
    sc = single[0]
    v = verify(sc, minimum_time.driver)
    assert v.mass_centre_velocity_m_s[0] == pytest.approx(0.05, rel=1e-6)
    assert v.residual_wave_max_m < 1e-6
    total = sc.config.mass_kg + sc.liquid_mass_kg
    first = min(t.model.lateral.omega[0] for t in sc.tanks)
    zvd_time = total * 0.05 / 10.0 + zvd(first).duration  # full-force step shaped by ZVD
    assert minimum_time.tf <= zvd_time


def test_bisection_on_tf_finds_the_same_minimum_time(single, minimum_time, monkeypatch):
    """Second method for minimum time: bisection on fixed-time feasibility, then the polish, gives
    the direct free-time solve's tf."""
    monkeypatch.setattr("slosh_ocp.ocp.DIRECT_MAX_ITER", 1)  # the direct free-time solve gives up
    bisected = solve(single[0], Maneuver("dv", "x", 0.05, 10.0, None))
    assert bisected.guess.startswith("bisection on tf, polished")
    assert bisected.tf == pytest.approx(minimum_time.tf, rel=1e-6)
    assert minimum_time.guess.startswith("free time directly")


def test_collocation_converges_under_mesh_refinement(single):
    sc = single[0]
    man = Maneuver("dv", "x", 0.05, 10.0, 20.0)
    objectives = [solve(sc, man, intervals=k).objective for k in (40, 80, 160)]
    assert abs(objectives[2] - objectives[1]) <= 1e-4 * abs(objectives[2])
    assert abs(objectives[2] - objectives[1]) < abs(objectives[1] - objectives[0])


@pytest.mark.parametrize("tf", [20.0, None], ids=["fixed-time", "minimum-time"])
def test_slew_is_achieved_rest_to_rest_and_slosh_free(single, tf):
    """Rest-to-rest slew of 0.1 rad about y with |My| <= 5 N m: the re-simulation ends on the
    demanded attitude, at rest, with no slosh; minimum time is no longer than the fixed time."""
    sc = single[0]
    sol = solve(sc, Maneuver("slew", "y", 0.1, 5.0, tf))
    v = verify(sc, sol.driver)
    assert 4 * np.arctan(v.final_state[7]) == pytest.approx(0.1, rel=1e-6)
    assert np.abs(v.final_state[[6, 8]]).max() < 1e-12
    assert np.abs(v.final_state[9:12]).max() < 1e-8  # rad/s
    assert v.residual_wave_max_m < 1e-6
    assert np.abs(sol.driver.values[:, 4]).max() <= 5.0 * (1 + 1e-8)
    assert sol.tf <= 20.0


@pytest.mark.parametrize("tf", [5.0, None], ids=["fixed-time", "free-time"])
def test_hand_assembled_derivatives_equal_casadi_ad(tf):
    """The per-point Jacobian and Hessian handed to IPOPT equal CasADi's own AD of the same NLP
    (an off-axis tank, so every coupling term is present; random scales and multipliers)."""
    doc = spacecraft_document([tank_entry("c", 0.4, 0.5, [0.3, 0.2, 0.1], "flat")], modes=2)
    sc = Spacecraft(parse_config(doc))
    rng = np.random.default_rng(7)
    scales = Scales(rng.uniform(0.5, 2.0, sc.nx), rng.uniform(0.5, 2.0, 6), 3.0)
    objective = Objective(time=0.0 if tf else 1.0, effort=1e-4, energy=3.0)
    Q = rng.normal(size=(sc.nx, sc.nx))
    nlp = transcribe(sc, 4, scales, 3, tf, 4.0, 2.0, objective, {"print_time": False}, Q @ Q.T,
                     terminal_condition(sc, Maneuver("slew", "y", 0.1, 3.0, tf, end="free"), 4.0))
    w, lam_f, lam_g = ca.MX.sym("w", nlp.mesh.size), ca.MX.sym("lf"), ca.MX.sym("lg", nlp.lbg.size)
    g = nlp.jacobian(w, [])[0]
    f = nlp.solver.get_function("nlp_f")(w, [])
    auto = ca.Function("auto", [w, lam_f, lam_g],
                       [ca.jacobian(g, w), ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), w)[0])])
    for _ in range(3):
        w0 = rng.normal(0.0, 0.3, nlp.mesh.size)
        if tf is None:
            w0[nlp.mesh.tf_index] = 1.2
        lf, lg = rng.normal(), rng.normal(size=nlp.lbg.size)
        J_auto, H_auto = (np.array(m) for m in auto(w0, lf, lg))
        J_hand = np.array(ca.densify(nlp.jacobian(w0, [])[1]))
        H_hand = np.array(ca.densify(nlp.hessian(w0, [], lf, lg)))
        assert np.abs(J_hand - J_auto).max() <= 1e-10 * np.abs(J_auto).max()
        assert np.abs(H_hand - H_auto).max() <= 1e-10 * np.abs(H_auto).max()


def test_slosh_energy_is_the_models_energy_with_the_body_at_rest(single):
    """The quadratic form priced at the end equals the coupled model's energy invariant when the
    body is at rest (the slosh coordinates alone), for any slosh state."""
    sc = single[0]
    x = np.zeros(sc.nx)
    x[12:] = np.random.default_rng(3).normal(0.0, 1e-2, sc.nx - 12)
    invariant = float(sc.invariants(x, sc.nominal_parameters)[3])
    assert slosh_energy(sc, x) == pytest.approx(invariant, rel=1e-12)
    Q = slosh_energy_matrix(sc)
    assert np.allclose(Q, Q.T) and np.linalg.eigvalsh(Q).min() > -1e-12


def test_free_end_without_slosh_price_is_the_rigid_body_optimum():
    """Free end, effort only, no rotation (huge inertia): the least-effort way to give the vehicle's
    momentum (m0 + m_L) dv in tf is the constant force (m0 + m_L) dv / tf (Cauchy-Schwarz)."""
    doc = spacecraft_document([tank_entry("c", 0.6, 0.694, [0, 0, 0], "flat")], modes=3, inertia=(1e9, 1e9, 1e9))
    sc = Spacecraft(parse_config(doc))
    sol = solve(sc, Maneuver("dv", "x", 0.05, 10.0, 20.0, end="free"))
    force = (sc.config.mass_kg + sc.liquid_mass_kg) * 0.05 / 20.0
    assert np.abs(sol.driver.values[:-1, 0] - force).max() < 1e-6 * force
    assert sol.objective == pytest.approx((force / 10.0) ** 2 * 20.0, rel=1e-8)
    v = verify(sc, sol.driver)
    assert v.mass_centre_velocity_m_s[0] == pytest.approx(0.05, rel=1e-6)
    assert v.residual_wave_max_m > 1e-3  # the unpriced slosh is left: a constant push of 20 s


def test_pricing_end_slosh_energy_trades_effort_for_less_slosh(single):
    """Weighted sum: as the energy weight grows, the re-simulated slosh energy left falls and the
    effort rises, never above the slosh-free optimum's effort (the free end is its relaxation),
    which it approaches."""
    sc = single[0]
    strict = solve(sc, Maneuver("dv", "x", 0.05, 10.0, 20.0))
    efforts, energies = [], []
    for weight in (1e1, 1e3, 1e5):
        sol = solve(sc, Maneuver("dv", "x", 0.05, 10.0, 20.0, end="free", objective=Objective(energy=weight)))
        v = verify(sc, sol.driver)
        assert v.mass_centre_velocity_m_s[0] == pytest.approx(0.05, rel=1e-6)
        efforts.append(sol.objective - weight * v.residual_slosh_energy_J)
        energies.append(v.residual_slosh_energy_J)
        assert sol.objective <= strict.objective * (1 + 1e-9)
    assert energies[0] > energies[1] > energies[2]
    assert efforts[0] < efforts[1] < efforts[2] <= strict.objective * (1 + 1e-6)
    assert efforts[2] == pytest.approx(strict.objective, rel=1e-3)


def test_free_end_slew_leaves_no_angular_momentum(single):
    """Free-end slews, unpriced and priced by slosh energy: the demanded attitude and no angular
    momentum left (body and liquid); the price cuts the slosh energy left a hundredfold, at an
    effort below the slosh-free optimum's (re-simulated)."""
    sc = single[0]
    strict = solve(sc, Maneuver("slew", "y", 0.1, 5.0, 20.0))
    energies = []
    for weight in (0.0, 1e4):
        sol = solve(sc, Maneuver("slew", "y", 0.1, 5.0, 20.0, end="free", objective=Objective(energy=weight)))
        v = verify(sc, sol.driver)
        assert 4 * np.arctan(v.final_state[7]) == pytest.approx(0.1, rel=1e-6)
        h = np.array(sc.invariants(v.final_state, sc.nominal_parameters)[2]).ravel()
        assert np.abs(h).max() < 1e-6 * 1600 * 0.1 / 20.0  # N m s, against the mean-rate momentum
        assert sol.objective <= strict.objective
        energies.append(v.residual_slosh_energy_J)
    assert energies[1] < 1e-2 * energies[0]


@pytest.fixture(scope="module")
def mirrored():
    """Two identical tanks mirrored in y: an x push leaves y, roll, yaw and the sine modes at zero."""
    tanks = [tank_entry(n, 0.4, 0.45, [0.0, y, 0.1], "flat") for n, y in (("p", 0.6), ("s", -0.6))]
    return Spacecraft(parse_config(spacecraft_document(tanks, modes=2)))


def test_dropping_symmetric_zero_states_keeps_the_optimum(mirrored, monkeypatch):
    """The NLP without the states the symmetry holds at zero has the full NLP's optimum; and a
    wrong idle set (every state below 10 % of its group's largest) is caught and solved in full."""
    man = Maneuver("dv", "x", 0.05, 10.0, 20.0)
    full = solve(mirrored, man, intervals=60, symmetry=False)
    reduced = solve(mirrored, man, intervals=60)
    assert reduced.objective == pytest.approx(full.objective, rel=1e-9)
    assert np.abs(reduced.driver.values - full.driver.values).max() < 1e-6 * 10.0
    monkeypatch.setattr("slosh_ocp.ocp.IDLE_FRACTION", 0.1)
    caught = solve(mirrored, man, intervals=60)
    assert caught.iterations > full.iterations  # the wrong reduced solve, then the full one
    assert caught.objective == pytest.approx(full.objective, rel=1e-9)


def test_reachable_slosh_of_mirrored_identical_tanks(mirrored):
    """An x push reaches, at first order, the N cosine-family lateral modes of the two tanks moving
    together (2N states' worth): not the sine or axisymmetric families, nor the tanks' difference."""
    sc, N = mirrored, mirrored.modes
    R = reachable_rows(sc, 0, 20.0, Scales(np.ones(sc.nx), np.ones(6), 1.0))
    assert R.shape[0] == 2 * N
    one, two = sc.tank_slice(0), sc.tank_slice(1)
    cosine = [n for n, name in enumerate(sc.state_names) if name.split(".")[-1][0] in "ac" and name[-1] == "1"]
    assert np.abs(np.delete(R, cosine, axis=1)).max() < 1e-12
    difference = np.zeros(sc.nx)
    difference[one] = np.random.default_rng(5).normal(size=one.stop - one.start)
    difference[two] = difference[one]
    mirrored_sum = difference.copy()
    difference[two] *= -1.0
    assert np.abs(R @ difference).max() < 1e-12 * np.abs(R @ mirrored_sum).max()


def test_reachable_end_relaxes_the_slosh_free_end(mirrored):
    """Only the first-order-reachable slosh at rest at the end: no costlier than every slosh state
    at rest, and the second-order leftovers are below a micrometre (re-simulated)."""
    strict = solve(mirrored, Maneuver("dv", "x", 0.05, 10.0, 20.0), intervals=60)
    relaxed = solve(mirrored, Maneuver("dv", "x", 0.05, 10.0, 20.0, end="reachable"), intervals=60)
    assert relaxed.objective <= strict.objective * (1 + 1e-9)
    v = verify(mirrored, relaxed.driver)
    assert v.residual_wave_max_m < 1e-6
    assert v.mass_centre_velocity_m_s[0] == pytest.approx(0.05, rel=1e-6)


def test_impossible_horizon_is_reported(single):
    with pytest.raises(OCPError, match="horizon is too short") as err:
        solve(single[0], Maneuver("dv", "x", 0.5, 10.0, 10.0))
    assert "Infeasible" in err.value.status


def test_ocp_cli_failure_exit_3_and_no_files(tmp_path, capsys):
    out = tmp_path / "ocp"
    code = main(["ocp", str(MODELS / "paper_single_tank.toml"), "--maneuver", "dv", "--amount", "0.5",
                 "--axis", "x", "--fmax", "10", "--tf", "10", "--out", str(out)])
    assert code == 3
    err = capsys.readouterr().err
    assert "horizon is too short" in err and "status" in err
    assert not out.exists()


def test_ocp_cli_free_end_priced_by_energy(tmp_path, capsys):
    """The CLI combines a free end with an energy price and records both in summary.json."""
    out = tmp_path / "ocp"
    assert main(["ocp", write_config(tmp_path, modes=2, meniscus="flat"), "--maneuver", "dv", "--amount", "0.02",
                 "--tf", "15", "--end", "free", "--energy-weight", "1e4", "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["end"] == "free"
    assert doc["objective_weights"] == {"time": 0.0, "effort": 1.0, "energy": 1e4}
    assert doc["mass_centre_velocity_m_s"][0] == pytest.approx(0.02, rel=1e-6)
    assert {"driver.csv", "timeseries.csv", "summary.json"} <= {p.name for p in out.iterdir()}


@pytest.mark.parametrize("args, option", [
    (["--maneuver", "jump", "--amount", "1", "--tf", "5"], "--maneuver"),
    (["--maneuver", "slew", "--amount", "4", "--tf", "5"], "--amount"),
    (["--maneuver", "dv", "--amount", "0.1", "--tf", "-5"], "--tf"),
    (["--maneuver", "dv", "--amount", "0.1", "--tf", "5", "--fmax", "0"], "--fmax"),
    (["--maneuver", "dv", "--amount", "0.1", "--tf", "5", "--end", "loose"], "--end"),
    (["--maneuver", "dv", "--amount", "0.1", "--tf", "5", "--time-weight", "1"], "--time-weight"),
    (["--maneuver", "dv", "--amount", "0.1", "--min-time", "--time-weight", "0"], "--time-weight"),
    (["--maneuver", "dv", "--amount", "0.1", "--tf", "5", "--energy-weight", "-1"], "--energy-weight"),
    (["--maneuver", "dv", "--amount", "0.1", "--tf", "5", "--effort-weight", "0"], "--effort-weight"),
    (["--maneuver", "dv", "--amount", "0.1", "--tf", "5", "--effort-weight", "nan"], "--effort-weight"),
])
def test_ocp_cli_bad_options(tmp_path, capsys, args, option):
    assert main(["ocp", str(MODELS / "paper_single_tank.toml"), *args, "--out", str(tmp_path / "o")]) == 2
    assert option in capsys.readouterr().err


def test_shape_cli_writes_files_and_summary(tmp_path, capsys):
    out = tmp_path / "shape"
    assert main(["shape", str(MODELS / "paper_single_tank.toml"), "--shaper", "zvd", "--driver", "step",
                 "--fmax", "10", "--axis", "x", "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"residual_wave_max_m", "residual_slosh_energy_J", "maneuver_time_s", "peak_force_N"} <= set(doc)
    names = sorted(p.name for p in out.iterdir())
    assert {"driver.csv", "timeseries.csv", "summary.json"} <= set(names)
    table = np.loadtxt(out / "driver.csv", delimiter=",", skiprows=1)
    assert doc["peak_force_N"] == pytest.approx(np.abs(table[:, 1:4]).max())
    assert doc["peak_force_N"] <= 10.0 + 1e-12  # impulses sum to one: never above the command
    assert doc["maneuver_time_s"] == pytest.approx(10.0 + doc["impulses"]["times_s"][-1], rel=1e-9)
    # The driver file round-trips through simulate --driver FILE.csv.
    assert main(["simulate", str(MODELS / "paper_single_tank.toml"), "--driver", str(out / "driver.csv"),
                 "--duration", "5", "--dt", "0.05", "--out", str(tmp_path / "sim")]) == 0


@pytest.mark.parametrize("shaper", ["zv", "zvd", "ei"])
def test_shaped_steps_leave_less_slosh_than_the_step(shaper, tmp_path, capsys):
    base = tmp_path / "base"
    assert main(["shape", str(MODELS / "paper_single_tank.toml"), "--shaper", shaper, "--out", str(base),
                 "--json"]) == 0
    shaped = json.loads(capsys.readouterr().out)["residual_wave_max_m"]
    plain = verify(Spacecraft(load_config(MODELS / "paper_single_tank.toml")), step(10.0, 10.0, "x"))
    assert shaped < 0.2 * plain.residual_wave_max_m
