"""Quick plots of a saved run: python research/vb/look.py NAME [t0 t1]."""

import sys
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

name = sys.argv[1]
d = np.load(Path(__file__).parent / "out" / f"{name}.npz")
t = d["time"]
t0, t1 = (float(sys.argv[2]), float(sys.argv[3])) if len(sys.argv) > 3 else (t[0], t[-1])
k = (t >= t0) & (t <= t1)
rows = [
    ("x", ["plant.x", "controller.x_ref", "reference.x_user"]),
    ("z", ["plant.z", "controller.z_ref", "reference.z_user"]),
    ("theta", ["plant.theta", "controller.theta_cmd", "controller.theta_ref"]),
    ("eMe", ["controller.eMe"]),
    ("forces", ["controller.F_X", "controller.F_Z"]),
    ("thrust", ["allocator.T_upper", "allocator.T_lower", "allocator.T_hat"]),
    ("M_y", ["controller.M_y"]),
    ("case", ["allocator.case_63"]),
    ("e_tilde", [f"controller.e_tilde[{i}]" for i in range(1, 10)]),
    ("K", ["controller.K_norm"]),
]
fig, axes = plt.subplots(len(rows), 1, figsize=(11, 2.0 * len(rows)), sharex=True)
for ax, (label, cols) in zip(axes, rows):
    for c in cols:
        if c in d:
            ax.plot(t[k], d[c][k], label=c.split(".")[-1], lw=0.8)
    ax.set_ylabel(label)
    ax.legend(fontsize=6, loc="upper left", ncol=5)
    ax.grid(alpha=0.3)
axes[-1].set_xlabel("t [s]")
fig.tight_layout()
out = Path(__file__).parent / "out" / f"{name}_{t0:g}_{t1:g}.png"
fig.savefig(out, dpi=80)
print(out)
