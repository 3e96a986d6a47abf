"""A Basilisk user's whole script: the reference of ``benchmarks/speed_simulate.py``.

Reads a vehicle written by ``slosh-ocp emm --basilisk FILE`` (hub, linearSpringMassDamper
particles, the thrust as extForceTorque), pushes it by 10 N along body x for 10 s and flies it
100 s with Basilisk's RK4 at dt = 0.01 s, records the spacecraft states and writes them as CSV:
what a Basilisk user runs to get the main job's answer, without figures. It imports nothing of
slosh_ocp, so timing it as a process times Basilisk alone.

    python benchmarks/basilisk_script.py VEHICLE.json OUT.csv

Prints one JSON line: the particles, the steps and the wall time of ``ExecuteSimulation`` (s).
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np
from Basilisk.simulation import extForceTorque, linearSpringMassDamper, spacecraft
from Basilisk.utilities import SimulationBaseClass, macros

DT_S, DURATION_S, PUSH_N, PUSH_S = 0.01, 100.0, 10.0, 10.0


def main(vehicle_path: str, out_path: str) -> None:
    with open(vehicle_path) as handle:
        doc = json.load(handle)
    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("slosh").addTask(sim.CreateNewTask("dynamics", macros.sec2nano(DT_S)))
    vehicle = spacecraft.Spacecraft()
    vehicle.ModelTag = doc["spacecraft"]["ModelTag"]
    for key, value in doc["spacecraft"]["hub"].items():
        setattr(vehicle.hub, key, value)
    particles = []
    for entry in doc["linearSpringMassDamper"]:
        particle = linearSpringMassDamper.LinearSpringMassDamper()
        for key, value in entry.items():
            setattr(particle, key, value)
        vehicle.addStateEffector(particle)
        particles.append(particle)
    thrust, push = extForceTorque.ExtForceTorque(), extForceTorque.ExtForceTorque()
    for key, value in doc["extForceTorque"].items():
        setattr(thrust, key, value)
    push.ModelTag = "push"
    for effector in (thrust, push):
        vehicle.addDynamicEffector(effector)
        sim.AddModelToTask("dynamics", effector)
    sim.AddModelToTask("dynamics", vehicle)
    recorder = vehicle.scStateOutMsg.recorder()
    sim.AddModelToTask("dynamics", recorder)
    sim.InitializeSimulation()
    start = time.perf_counter()
    for until, force in ((PUSH_S, PUSH_N), (DURATION_S, 0.0)):
        push.extForce_B = [force, 0.0, 0.0]
        sim.ConfigureStopTime(macros.sec2nano(until))
        sim.ExecuteSimulation()
    execute_s = time.perf_counter() - start
    table = np.column_stack([recorder.times() * 1e-9, recorder.sigma_BN, recorder.omega_BN_B, recorder.r_CN_N,
                             recorder.v_CN_N])
    header = "t,sigma1,sigma2,sigma3,wx,wy,wz,x_cm_N,y_cm_N,z_cm_N,vx_cm_N,vy_cm_N,vz_cm_N"
    np.savetxt(out_path, table, delimiter=",", fmt="%.15g", header=header, comments="")
    print(json.dumps({"particles": len(particles), "steps": int(round(DURATION_S / DT_S)), "execute_s": execute_s}))


if __name__ == "__main__":
    main(*sys.argv[1:3])
