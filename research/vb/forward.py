"""Frozen-loop spectra in forward flight: which part of the loop (aero, adaptive gains) makes it unstable."""

import sys

sys.path.insert(0, "research/vb")
import dataclasses

import numpy as np
import sim

from cosim.paper.loop_linearization import FrozenLoop, loop_state, spectrum
from fmus.controller.output_laws import N_K

sim.SNAPSHOTS = []
args = dict(a.split("=", 1) for a in sys.argv[2:])
sim.run("fwd", float(sys.argv[1]), lin=(float(sys.argv[1]) - 0.001,), **args)
snap = sim.SNAPSHOTS[-1]
ctrl = snap["ctrl"]
print("state", {k: round(v, 3) for k, v in snap["state"].items()})


def eig(c, plant):
    loop = FrozenLoop(c, plant, reference=snap["ref"], t=snap["t"])
    return spectrum(loop.jacobian(loop_state(snap["state"], c.s)))[:4]


print("as run              ", np.round(eig(ctrl, snap["plant"]), 3))
import copy

c2 = copy.deepcopy(ctrl)
k2 = c2.k.copy()
k2[N_K:] = 0.0
c2.k = k2
print("K_g = 0             ", np.round(eig(c2, snap["plant"]), 3))
c3 = copy.deepcopy(ctrl)
k3 = ctrl.laws.initial_gains(ctrl.design, ctrl.params).copy()
k3[N_K:] = 0.0
c3.k = k3
print("K nominal, K_g = 0  ", np.round(eig(c3, snap["plant"]), 3))
noaero = dataclasses.replace(snap["plant"], rho=0.0)
print("nominal, rho = 0    ", np.round(eig(c3, noaero), 3))
for name in ("C_l0", "C_la", "C_d0", "C_da", "C_m0", "C_ma"):
    pl = dataclasses.replace(snap["plant"], **{name: 0.0})
    print(f"nominal, {name} = 0 ", np.round(eig(c3, pl), 3))
