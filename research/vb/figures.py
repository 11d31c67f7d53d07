"""docs/figures/vb_extended_spectra.png, the figure of section 2.5 of docs/output-tracking-extended.md.

Left: the paper's design (reproduction preset), its loop linearized at hover on the smooth branch of (58)
(cosim/paper/linearization.py), against the extended design's A~_ref (the loop at hover, K~_g = 0) and
A~_transient (K~_g = K~_e). Right: max Re lambda(A~_ref + s B~ K~_e^T) of the extended design for K~_g frozen
at s K~_e, s in [1e-8, 1]. Both designs as the controller builds them (M~ shipped, docs/dependencies.md).

python research/vb/figures.py [FOLDER]      (about 3 s; FOLDER default docs/figures, the PNG there is replaced)
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from design_numbers import SEGMENT, preset_params  # noqa: E402

from cosim.paper.linearization import hover_spectrum  # noqa: E402
from fmus.controller.extended_design import build_design  # noqa: E402

DOCS = Path(__file__).resolve().parents[2] / "docs" / "figures"


def spectra_figure(folder: Path = DOCS) -> Path:
    """Draw both panels into ``folder``/vb_extended_spectra.png and return its path."""
    p0 = preset_params("reproduction")
    d0 = build_design(p0)
    d1 = build_design(preset_params("extended"))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    ax = axes[0]
    paper_ev = hover_spectrum(d0, p0, "smooth")
    ax.plot(paper_ev.real, paper_ev.imag, "rx", ms=8, label="paper design (reproduction), loop at hover, smooth (58)")
    ev = np.linalg.eigvals(d1.A_ref)
    ax.plot(ev.real, ev.imag, "bo", mfc="none", label="extended: loop at hover = A~_ref")
    ev = np.linalg.eigvals(d1.A_transient)
    ax.plot(ev.real, ev.imag, "g^", mfc="none", label="extended: A~_transient (K~_g = K~_e)")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlim(-16.0, 8.0)
    far = ", ".join(f"{e.real:.1f}" for e in paper_ev if e.real < -16.0)
    ax.text(-15.5, -9.0, f"paper design also at {far} (off scale)", fontsize=7)
    ax.set_xlabel("Re lambda [1/s]")
    ax.set_ylabel("Im lambda [rad/s]")
    ax.set_title("Linearized loop at hover, frozen gains")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax = axes[1]
    re = [np.max(np.linalg.eigvals(d1.A_ref + s * d1.B_tilde @ d1.K_e.T).real) for s in SEGMENT]
    ax.semilogx(SEGMENT, re, "b-", label="extended")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("s (K~_g frozen at s K~_e)")
    ax.set_ylabel("max Re lambda(A~_ref + s B~ K~_e^T)")
    ax.set_title("Design loop along K~_g = s K~_e")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / "vb_extended_spectra.png"
    fig.savefig(out, dpi=110)
    return out


if __name__ == "__main__":
    print(spectra_figure(Path(sys.argv[1]) if len(sys.argv) > 1 else DOCS))
