"""The figures of docs/payload.md, from the flights in research/payload/out/ and out/spectra.json (~10 s).

python research/payload/figures.py      (after queue.sh and spectra.py)

mechanism.png: the reproduction preset's flights for true masses 0.8 ... 1.2 x 2 kg (pitch, pitch error against
theta_max, e^T M e / bound). spectra.png: the pitch mode of the frozen loop along those flights and at hover.
roles.png: one change at a time on the 0.9 x vehicle. extension.png: the payload extension at the corners of
m, I_y in [0.8, 1.2] and the nominal vehicle, next to the reproduction preset.
"""

from __future__ import annotations

import json
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from flight import HERE  # noqa: E402

from fmus.controller.payload import damping, hover_modes  # noqa: E402

OUT = HERE / "out"
FIG = HERE.parents[1] / "docs" / "figures" / "payload"
THETA_MAX = math.radians(35.0)
MASSES = {"m0.8": 0.8, "m0.9": 0.9, "nominal": 1.0, "m1.1": 1.1, "m1.2": 1.2}
COLORS = {0.8: "tab:red", 0.9: "tab:orange", 1.0: "tab:blue", 1.1: "tab:green", 1.2: "tab:purple"}


def load(label: str) -> dict[str, np.ndarray]:
    with np.load(OUT / f"{label}.npz") as f:
        return {k: f[k] for k in f.files}


def _end(ax: plt.Axes, c: dict, color: str) -> None:
    ax.plot(c["t"][-1], 0, "x", color=color, ms=8, clip_on=False)


def mechanism() -> None:
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    for label, m in MASSES.items():
        c = load(label)
        s = c["t"] <= 40.0
        t, col = c["t"][s], COLORS[m]
        name = f"m = {m:g} x 2 kg" + ("" if len(c["t"]) > 4900 else f" (stopped at {c['t'][-1]:.1f} s)")
        ax[0].plot(t, c["theta"][s], color=col, lw=1, label=name)
        ax[1].plot(t, np.abs(c["theta_cmd"][s] - c["theta"][s]), color=col, lw=1)
        ax[2].semilogy(t, c["eMe"][s] / c["level"][0], color=col, lw=1)
    ax[0].axhline(math.pi / 2, color="k", lw=0.5)
    ax[0].set_ylabel("theta [rad]")
    ax[0].set_ylim(-0.5, 3.3)
    ax[1].axhline(THETA_MAX, color="k", ls="--", lw=1)
    ax[1].text(0.5, THETA_MAX + 0.05, "theta_max = 35 deg: cases 4/5 of (63)/(64) cut the thrust", fontsize=8)
    ax[1].set_ylabel("|theta_cmd - theta| [rad]")
    ax[1].set_ylim(0, 2.0)
    ax[2].axhline(1.0, color="k", ls="--", lw=1)
    ax[2].set_ylabel("e^T M e / bound")
    ax[2].set_ylim(1e-5, 3)
    ax[2].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.axvline(24.95, color="grey", lw=0.8, ls=":")
    ax[0].text(25.1, 3.0, "x_user reaches 110 m (deceleration from 23.7 s)", fontsize=8, color="grey")
    ax[0].legend(loc="lower left", fontsize=8, ncol=3)
    fig.suptitle("Reproduction preset, 1 ms, true mass 0.8-1.2 x the controller's 2 kg (I_y nominal)", fontsize=11)
    fig.tight_layout()
    fig.savefig(FIG / "mechanism.png", dpi=110)
    plt.close(fig)


def spectra() -> None:
    data = json.loads((OUT / "spectra.json").read_text())
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.8))
    for f in data["flights"].values():
        m = f["mass"]
        t = np.array([r["t"] for r in f["rows"]])
        z = np.array([-r["smooth"][0] / math.hypot(*r["smooth"]) for r in f["rows"]])
        ax[0].plot(t, z, "o-", ms=3, color=COLORS[m], label=f"{m:g} x 2 kg")
    ax[0].axhline(0, color="k", lw=0.8)
    ax[0].set_xlabel("t [s] (recorded gains, state and x_ref)")
    ax[0].set_ylabel("damping ratio of the pitch mode")
    ax[0].set_title("frozen loop along the flight ((58) smooth branch)", fontsize=10)
    ax[0].set_ylim(-0.2, 0.45)
    ax[0].legend(fontsize=8)
    ms = np.linspace(0.75, 1.25, 51)
    for name, kw, ls in (
        ("reproduction (5 rad/s, zeta 0.4)", {}, "-"),
        ("K_g(t0) = 1e-4 K_e", {"K_g_scale": 1e-4}, ":"),
        ("inner 6 rad/s, zeta 0.6", {"K_P_inner": 36.0, "K_D_inner": 7.2}, "-."),
        ("payload: inner 6 rad/s, zeta 0.4", {"K_P_inner": 36.0, "K_D_inner": 4.8}, "--"),
    ):
        for inertia, col in ((0.8, "tab:green"), (1.0, "tab:blue"), (1.2, "tab:red")):
            z = [damping(hover_modes(lam=1 / m, mu=1 / inertia, **kw)[0]) for m in ms]
            ax[1].plot(ms, z, ls=ls, color=col, lw=1.3, label=name if inertia == 1.0 else None)
    ax[1].axhline(0, color="k", lw=0.8)
    ax[1].set_xlabel("true m / controller's m")
    ax[1].set_ylabel("damping ratio of the pitch mode at hover")
    ax[1].set_title("hover, nominal gains; I_y x 0.8 green, 1.0 blue, 1.2 red", fontsize=10)
    ax[1].legend(fontsize=7, loc="upper left")
    ax[1].set_ylim(-0.15, 0.6)
    for kw, mk, name in (({}, "o", "reproduction"), ({"K_P_inner": 36.0, "K_D_inner": 4.8}, "s", "payload")):
        for m in (0.8, 0.9, 1.0, 1.1, 1.2):
            s = hover_modes(lam=1 / m, **kw)[0]
            ax[2].plot(s.real, s.imag, mk, color=COLORS[m], mfc="none" if name == "payload" else COLORS[m])
        ax[2].plot([], [], mk, color="k", mfc="none" if name == "payload" else "k", label=name)
    ax[2].axvline(0, color="k", lw=0.8)
    ax[2].set_xlabel("Re s [1/s]")
    ax[2].set_ylabel("Im s [rad/s]")
    ax[2].set_title("pitch mode at hover, m 0.8 (red) ... 1.2 (purple) x 2 kg", fontsize=10)
    ax[2].legend(fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(FIG / "spectra.png", dpi=110)
    plt.close(fig)


ROLES = (
    ("m0.9", "reproduction"),
    ("dz_off_m0.9", "(58) without its dead zone (eps_X = eps_Z = 1e-9 N)"),
    ("full_m0.9", "(63)/(64) cases 4/5 'full' (no thrust cut)"),
    ("kg1e-4_m0.9", "K_g(t0) = 1e-4 K_e (not 1e-3)"),
    ("pay_m0.9_I1.0", "inner reference model 6 rad/s, zeta 0.4 (the payload extension)"),
)


def roles() -> None:
    fig, ax = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    for (label, name), col in zip(ROLES, ("k", "tab:orange", "tab:red", "tab:green", "tab:blue"), strict=True):
        c = load(label)
        s = c["t"] >= 15.0
        end = "" if len(c["t"]) > 4900 else f", stopped at {c['t'][-1]:.1f} s"
        ax[0].plot(c["t"][s], np.abs(c["theta_cmd"][s] - c["theta"][s]), color=col, lw=1, label=name + end)
        ax[1].semilogy(c["t"][s], c["eMe"][s] / c["level"][0], color=col, lw=1)
    ax[0].axhline(THETA_MAX, color="k", ls="--", lw=1)
    ax[0].set_ylabel("|theta_cmd - theta| [rad]")
    ax[0].set_ylim(0, 2.0)
    ax[0].legend(fontsize=8, loc="upper left")
    ax[1].axhline(1.0, color="k", ls="--", lw=1)
    ax[1].set_ylabel("e^T M e / bound")
    ax[1].set_ylim(1e-5, 3)
    ax[1].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle("One change at a time, true mass 0.9 x 2 kg, 1 ms", fontsize=11)
    fig.tight_layout()
    fig.savefig(FIG / "roles.png", dpi=110)
    plt.close(fig)


CORNERS = ((0.8, 0.8), (0.8, 1.2), (1.0, 1.0), (1.2, 0.8), (1.2, 1.2))


def extension() -> None:
    fig, ax = plt.subplots(2, 2, figsize=(14, 7), sharex=True)
    cols = ("tab:red", "tab:orange", "tab:blue", "tab:green", "tab:purple")
    for (m, i), col in zip(CORNERS, cols, strict=True):
        for j, label in enumerate(("nominal" if (m, i) == (1.0, 1.0) else f"rep_m{m}_I{i}", f"pay_m{m}_I{i}")):
            c = load(label)
            end = "" if len(c["t"]) > 4900 else f", stopped at {c['t'][-1]:.1f} s"
            ax[0, j].plot(c["t"], c["theta"], color=col, lw=0.9, label=f"m {m:g}, I_y {i:g}{end}")
            ax[1, j].semilogy(c["t"], c["eMe"] / c["level"][0], color=col, lw=0.9)
    titles = ("reproduction preset", "payload extension: inner reference model 6 rad/s (zeta 0.4 kept)")
    for j, title in enumerate(titles):
        ax[0, j].set_title(title, fontsize=10)
        ax[0, j].set_ylim(-0.5, 3.3)
        ax[0, j].legend(fontsize=8, loc="lower left")
        ax[1, j].axhline(1.0, color="k", ls="--", lw=1)
        ax[1, j].set_ylim(1e-5, 3)
        ax[1, j].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("theta [rad]")
    ax[1, 0].set_ylabel("e^T M e / bound")
    for a in ax.ravel():
        a.grid(alpha=0.3)
    fig.suptitle("True m and I_y at the corners of [0.8, 1.2] x the controller's values, 1 ms, 0-50 s", fontsize=11)
    fig.tight_layout()
    fig.savefig(FIG / "extension.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    FIG.mkdir(parents=True, exist_ok=True)
    mechanism()
    spectra()
    roles()
    extension()
