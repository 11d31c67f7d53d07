"""Figures of docs/output-tracking-extended.md from the design and the campaign results (research/vb/out)."""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, str(Path(__file__).parents[2] / "tests"))
from test_vb_extended import extended_params  # noqa: E402

from cosim.paper.linearization import hover_spectrum  # noqa: E402
from fmus.controller.extended_design import build_design  # noqa: E402
from fmus.controller.output_design import build_output_design  # noqa: E402
from fmus.controller.output_parameters import OutputParams  # noqa: E402

HERE = Path(__file__).parent
DOCS = HERE.parents[1] / "docs" / "figures"


def spectra_figure() -> Path:
    repro = dict(output_sign="lyapunov", K_hat0_scale=1.0, K_g0_scale=0.001, output_y="model", integral_start="trim")
    p0 = OutputParams.paper(**repro)
    d0 = build_output_design(p0)
    d1 = build_design(extended_params())
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    ax = axes[0]
    ev = hover_spectrum(d0, p0, "smooth")
    ax.plot(ev.real, ev.imag, "rx", ms=8, label="paper design (reproduction), loop at hover, smooth (58)")
    ev = np.linalg.eigvals(d1.A_ref)
    ax.plot(ev.real, ev.imag, "bo", mfc="none", label="extended: loop at hover = A~_ref")
    ev = np.linalg.eigvals(d1.A_transient)
    ax.plot(ev.real, ev.imag, "g^", mfc="none", label="extended: A~_transient (K~_g = K~_e)")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlim(-16.0, 8.0)
    far = ", ".join(f"{e.real:.1f}" for e in hover_spectrum(d0, p0, "smooth") if e.real < -16.0)
    ax.text(-15.5, -9.0, f"paper design also at {far} (off scale)", fontsize=7)
    ax.set_xlabel("Re lambda [1/s]")
    ax.set_ylabel("Im lambda [rad/s]")
    ax.set_title("Linearized loop at hover, frozen gains")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax = axes[1]
    s = np.concatenate((np.logspace(-8, -1, 29), np.linspace(0.1, 1.0, 37)))
    for d, label, style in ((d1, "extended", "b-"),):
        re = [np.max(np.linalg.eigvals(d.A_ref + x * d.B_tilde @ d.K_e.T).real) for x in s]
        ax.semilogx(s, re, style, label=label)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("s (K~_g frozen at s K~_e)")
    ax.set_ylabel("max Re lambda(A~_ref + s B~ K~_e^T)")
    ax.set_title("Design loop along K~_g = s K~_e")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    DOCS.mkdir(parents=True, exist_ok=True)
    out = DOCS / "vb_extended_spectra.png"
    fig.savefig(out, dpi=110)
    return out


def frozen_figure() -> Path | None:
    files = [
        (HERE / "out" / f"{n}.npz", label) for n, label in (("spec_ext", "extended"), ("spec_repro", "reproduction"))
    ]
    files = [(f, label) for f, label in files if f.exists()]
    if not files:
        return None
    fig, ax = plt.subplots(figsize=(10, 3.6))
    for f, label in files:
        d = np.load(f)
        sp = d["spectra"]
        if sp.size:
            ax.plot(sp[:, 0].real, np.max(sp[:, 1:].real, axis=1), ".-", label=f"{label} preset")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("max Re lambda [1/s]")
    ax.set_title("Whole loop linearized along the run (gains, x~_ref frozen at their values at t)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = DOCS / "vb_extended_frozen_loop.png"
    fig.savefig(out, dpi=110)
    return out


if __name__ == "__main__":
    print(spectra_figure())
    print(frozen_figure())
