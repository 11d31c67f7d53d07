"""Frozen-loop spectra of the payload study (docs/payload.md, section 1): the pitch mode along the flight and at hover.

python research/payload/spectra.py      (~20 s; needs the flights of queue.sh in research/payload/out/)

1. Along each recorded flight (reproduction preset, true mass 0.8 ... 1.2 x 2 kg), every 0.5 s from 20 s to the
   end of the run (at most 40 s): the loop of :mod:`frozen` linearized at the recorded state with the recorded
   gains, on the branch of (58) the state is in ("as is") and on its smooth branch (dead zone removed).
2. At hover at x = 110 m with the nominal gains and the weight learned (Theta_outer(5,2) = the true m): the pitch
   mode for masses 0.8 ... 1.2, I_y 0.8 ... 1.2, and one change at a time (K_g(t0), the inner reference model).

The pitch mode is :func:`frozen.pitch_mode`: the least damped oscillatory plant mode in 2-8 rad/s (3-4.6 rad/s
along the flights, :data:`FLIGHT_BAND`).
Writes research/payload/out/spectra.json.
"""

from __future__ import annotations

import json
import math

import numpy as np
from flight import HERE, preset_values
from frozen import FrozenLoop, load_snapshots, loop_at, pitch_mode, zeta

from fmus.controller.parameters import ControllerParams
from fmus.controller.state_tracking import StateTrackingController
from fmus.plant.dynamics import PlantParameters

MASSES = (0.8, 0.9, 1.0, 1.1, 1.2)
#: Frequencies [rad/s] of the pitch-position mode along the reproduction flights (3.8-4.4 at hover): outside it, a
#: point far from hover, where the mode has split or moved, is reported as NaN (a gap in the figure).
FLIGHT_BAND = (3.0, 4.6)
#: Index of Theta_outer(5,2) (the gain of the g regressor in the z column of K_outer) in the flat gain vector.
G_ROW = 5 + 10 * 2 + 1


def along_flight(label: str, mass: float, values: dict | None = None) -> list[dict]:
    """The pitch mode at every snapshot of a recorded flight, as is and on the smooth branch of (58)."""
    values = values or preset_values()
    plant = PlantParameters(m=2.0 * mass)
    rows = []
    for t, snap in sorted(load_snapshots(label).items()):
        row = {"t": t}
        for key, smooth in (("as_is", False), ("smooth", True)):
            loop, w = loop_at(snap, values, plant, smooth_58=smooth)
            J = loop.jacobian(w)
            s = pitch_mode(J, FLIGHT_BAND)
            row[key] = [s.real, s.imag]
            row[key + "_max_re"] = float(np.max(np.linalg.eigvals(J).real))
        rows.append(row)
    return rows


def at_hover(mass: float = 1.0, inertia: float = 1.0, sets: dict | None = None) -> complex:
    """The pitch mode at hover at x = 110 m, nominal gains with the true weight learned, smooth branch of (58)."""
    v = preset_values()
    v.update(sets or {})
    c = StateTrackingController(ControllerParams.paper(**v))
    hover = (110.0, -2.0, 0.0, 0.0, math.pi / 2, 0.0)
    c.start(30.0, hover)
    k = c.k.copy()
    k[G_ROW] = 2.0 * mass
    c.k = k
    plant = PlantParameters(m=2.0 * mass, I_y=0.08 * inertia)
    loop = FrozenLoop(c, plant, (110.0, -2.0, 0.0, 0.0, 0.0, 0.0), 30.0, smooth_58=True)
    return pitch_mode(loop.jacobian(np.array([*hover, *c.x_ref])))


HOVER_VARIANTS = {
    "reproduction": {},
    "K_g(t0) = 1e-4 K_e": {"K_g0_scale": 1e-4},
    "K_g(t0) = 3e-3 K_e": {"K_g0_scale": 3e-3},
    "inner 5 rad/s, zeta 0.6 (K_D 6)": {"K_D_inner": 6.0},
    "inner 5 rad/s, zeta 0.72 (K_D 7.2)": {"K_D_inner": 7.2},
    "inner 6 rad/s, zeta 0.4 (payload extension)": {"K_P_inner": 36.0, "K_D_inner": 4.8},
    "inner 6 rad/s, zeta 0.6": {"K_P_inner": 36.0, "K_D_inner": 7.2},
}


def main() -> None:
    out: dict = {"flights": {}, "hover": {}}
    for m in MASSES:
        label = "nominal" if m == 1.0 else f"m{m}"
        out["flights"][label] = {"mass": m, "rows": along_flight(label, m)}
    for name, sets in HOVER_VARIANTS.items():
        grid = {}
        for m in MASSES:
            for inertia in (0.8, 1.0, 1.2):
                s = at_hover(m, inertia, sets)
                grid[f"{m},{inertia}"] = [s.real, s.imag]
        out["hover"][name] = {"sets": sets, "modes": grid}
    (HERE / "out" / "spectra.json").write_text(json.dumps(out, indent=1))
    for label, f in out["flights"].items():
        z = [(r["t"], zeta(complex(*r["smooth"])), abs(complex(*r["smooth"]))) for r in f["rows"] if r["t"] >= 24.0]
        print(label, " ".join(f"{t:g}:{zz:.3f}@{w:.2f}" for t, zz, w in z[::2]))
    for name, h in out["hover"].items():
        print(f"{name:40s}", " ".join(f"{k}:{zeta(complex(*v)):.3f}" for k, v in h["modes"].items()))


if __name__ == "__main__":
    main()
