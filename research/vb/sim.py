"""Run the output-tracking scenario in-process with extra controller settings; print how it ended.

Usage: python research/vb/sim.py NAME STOP [preset] [key=value ...]   (keys without the 'controller.' prefix
are controller parameters). Saves research/vb/out/NAME.npz with the recorded columns.
"""

import sys
import time
from pathlib import Path

import numpy as np

from cosim import runner
from cosim.paper.metrics import OUTPUT_ERROR_COLUMNS, compute_metrics

OUT = Path(__file__).parent / "out"


def frozen_spectrum(master, t):
    """Eigenvalues of the loop linearized at the current state with the controller's gains frozen."""
    from cosim.paper.loop_linearization import Allocation, FrozenLoop, loop_state
    from fmus.plant.dynamics import STATE_NAMES

    comps = master.components
    ctrl = comps["controller"].slave.controller
    plant = comps["plant"].slave
    alloc = comps["allocator"].slave
    ref = comps["reference"].slave.values
    state = {n: float(v) for n, v in zip(STATE_NAMES, plant.state)}
    loop = FrozenLoop(
        ctrl,
        plant.params,
        Allocation(alloc.l, alloc.theta_max, alloc.large_error_thrust),
        (float(ref["x_user"]), float(ref["z_user"])),
        t,
    )
    from cosim.paper.loop_linearization import spectrum

    J = loop.jacobian(loop_state(state, ctrl.s))
    if SNAPSHOTS is not None:
        import copy

        SNAPSHOTS.append(
            dict(
                t=t,
                ctrl=copy.deepcopy(ctrl),
                state=state,
                plant=plant.params,
                ref=(float(ref["x_user"]), float(ref["z_user"])),
            )
        )
    return spectrum(J)


SNAPSHOTS = None


def run(name, stop, preset="reproduction", law="mrac-pp-output", step=None, lin=(), **sets):
    sets = {(k if "." in k else f"controller.{k}"): str(v) for k, v in sets.items()}
    r = runner.prepare(scenario="output-tracking", law=law, preset=preset, sets=sets, stop_time=stop, step=step)
    from cosim.loop.inprocess import InProcessMaster

    t0 = time.time()
    limits = {k: v for k, v in r.scenario.limits.items() if k.split(".")[0] in r.system.components}
    master = InProcessMaster(r.system)
    gains, gt, spectra = [], [], []

    lin_k = {int(round(float(tl) / r.step)) for tl in lin}

    def progress(k, n):
        if k in lin_k:
            ev = frozen_spectrum(master, k * r.step)
            spectra.append((k * r.step, *ev))
            print(f"   t={k * r.step:.3f} frozen loop: " + " ".join(f"{e.real:.3f}{e.imag:+.3f}j" for e in ev[:4]))
        if k % 50 == 0:
            gains.append(master.components["controller"].slave.controller.k.copy())
            gt.append(k * r.step)

    res = master.run(r.stop_time, r.step, max_abs=limits, progress=progress)
    wall = time.time() - t0
    m = compute_metrics(res, OUTPUT_ERROR_COLUMNS, step=r.step)
    OUT.mkdir(exist_ok=True)
    np.savez_compressed(
        OUT / f"{name}.npz",
        time=res.time,
        gains=np.array(gains),
        spectra=np.array(spectra),
        gains_t=np.array(gt),
        **{k: np.asarray(v) for k, v in res.columns.items()},
    )
    print(
        f"{name}: t_end={res.time[-1]:.3f} completed={res.completed} wall={wall:.0f}s "
        f"ratio={m['bound_ratio_max']} L2={m['L2_error']} Linf={m['Linf_error']} Tpeak={m['peak_thrust']}"
    )
    if not res.completed:
        print("   ", res.stop_reason[:300])
    return res, m


if __name__ == "__main__":
    name, stop = sys.argv[1], float(sys.argv[2])
    args = sys.argv[3:]
    preset = "reproduction"
    if args and "=" not in args[0]:
        preset, args = args[0], args[1:]
    kv = dict(a.split("=", 1) for a in args)
    step = float(kv.pop("step")) if "step" in kv else None
    law = kv.pop("law", "mrac-pp-output")
    lin = tuple(kv.pop("lin").split(",")) if "lin" in kv else ()
    run(name, stop, preset, law, step, lin, **kv)
