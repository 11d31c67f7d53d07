"""The loop linearized at hover (frozen nominal K~, K~_g = 0 or K~_e) against the design's A~_ref, A~_transient."""

import math
import sys

import numpy as np

sys.path.insert(0, "research/vb")
from design_report import BASE, weights

from cosim.paper.loop_linearization import FrozenLoop, loop_state, spectrum
from fmus.controller.output_laws import N_K
from fmus.controller.output_parameters import OutputParams
from fmus.controller.output_tracking import OutputTrackingController
from fmus.plant.dynamics import PlantParameters


def hover_check(values, kg="zero"):
    p = OutputParams.paper(**values)
    c = OutputTrackingController(p)
    hover = {"x": 0.0, "z": 0.0, "vx": 0.0, "vz": 0.0, "theta": math.pi / 2, "q": 0.0}
    c.start(0.0, hover)
    k = c.k.copy()
    k[N_K:] = 0.0 if kg == "zero" else c.design.K_e.ravel()
    c.k = k
    loop = FrozenLoop(c, PlantParameters.table2())
    J = loop.jacobian(loop_state(hover, c.s))
    return spectrum(J), c.design


if __name__ == "__main__":
    v = {**BASE, **weights([0.1, 10, 2, 0.3, 1, 5, 1, 5, 1], [0.5, 5, 5])}
    ev, d = hover_check(v)
    print("loop  ", np.round(np.sort_complex(ev), 4))
    print("A~_ref", np.round(np.sort_complex(np.linalg.eigvals(d.A_ref)), 4))
    ev, d = hover_check(v, "K_e")
    print("loop K_e", np.round(np.sort_complex(ev), 3))
    print("A~_tr   ", np.round(np.sort_complex(np.linalg.eigvals(d.A_transient)), 3))
    # the paper's design (reproduction preset readings) through the same loop
    pv = dict(output_sign="lyapunov", K_hat0_scale=1.0, K_g0_scale=0.001, output_y="model", integral_start="trim")
    ev, d = hover_check(pv)
    print("paper design loop (printed dead zone)", np.round(ev[:3], 3))
    ev, d = hover_check({**pv, "pitch_dead_zone": "zero-thrust"})
    print("paper design loop (zero-thrust zone)", np.round(ev[:3], 3))
