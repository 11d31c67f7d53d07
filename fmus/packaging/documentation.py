"""``documentation/index.html`` of an FMU (FMI 2.0 section 2.1: the entry point of the FMU's documentation).

Written from what the build knows for certain: the model's README (what it computes, with the paper's
equation numbers), its port declarations (every input, output and parameter with unit, start value, valid
range and description; a choice's items, each with its value and description, as its Enumeration declares
them), the closed loop it belongs in, and what the host must provide. Every text a port or README holds is
HTML-escaped.
"""

from __future__ import annotations

import html
import math
import platform

from ..common.ports import INPUT, OUTPUT, PARAMETER, Port
from .catalog import FmuSpec
from .native import PackageBuild

#: The project's closed loop (optional components in brackets), as the master wires it.
LOOP = """\
  Reference --(x_user, z_user, vx_user, vz_user, ax_user, az_user)--> MRACController (or PDController)
  MRACController --(F_X, F_Z, M_y, theta_cmd)--> ThrustAllocator --(T_upper, T_lower)--> [Motors] --> QuadBiplane
  QuadBiplane --(x, z, vx, vz, theta, q)--> [Sensors] --> MRACController, ThrustAllocator (theta)
  [Wind] --(w_x, w_z)--> QuadBiplane
"""

HOST = (
    "A CPython (3.10 or newer; the FMU was built and tested with the Python of its build) with numpy and "
    "scipy importable; a missing package is named, with the Python searched, in fmi2Instantiate's fatal "
    "message. The FMU ships its Python sources and pythonfmu's in resources/; its binary loads the host's "
    "libpython (`tailsitter build --embed-python` makes FMUs for C hosts without Python). MRACController "
    "needs cvxpy and Clarabel only for an output-tracking design with M_tilde_source = 'lmi' other than the "
    "published presets' (they ship their M~)."
)


def _value(v: object) -> str:
    if isinstance(v, float):
        if abs(v) >= 1e300:
            return "none (the largest double)" if v > 0 else "none (minus the largest double)"
        return repr(v)
    return repr(v) if isinstance(v, str) else str(v)


def _range(p: Port) -> str:
    """The valid range as HTML: a choice's items (value, name, description), else ``[low, high]``."""
    e = html.escape
    if p.choices:
        items = zip(p.choices, p.items, strict=True)
        return (
            "<ul>" + "".join(f"<li>{k} <code>{e(n)}</code>: {e(t)}</li>" for k, (n, t) in enumerate(items, 1)) + "</ul>"
        )
    lo = "" if p.low is None or not math.isfinite(p.low) else _value(float(p.low))
    hi = "" if p.high is None or not math.isfinite(p.high) else _value(float(p.high))
    return e(f"[{lo or '-inf'}, {hi or 'inf'}]") if lo or hi else ""


def _start(p: Port) -> str:
    """The start value; a choice's with its item value, as the Enumeration's start holds it."""
    return f"{_value(p.start)} ({p.item_value(p.start)})" if p.choices else _value(p.start)


def _table(ports: list[Port], start: bool) -> str:
    head = "<tr><th>name</th><th>type</th><th>unit</th>" + ("<th>start</th><th>range</th>" if start else "")
    rows = [head + "<th>description</th></tr>"]
    e = html.escape
    for p in ports:
        kind = f"{p.fmi_type} {p.type_name}" if p.choices else p.kind
        cells = [e(p.name), e(kind), e(p.unit or "-")]
        if start:
            cells += [e(_start(p)), _range(p)]
        cells.append(e(p.description))
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    return "<table>\n" + "\n".join(rows) + "\n</table>"


def native_html(hot: PackageBuild | None) -> str:
    """What the build compiled: each hot module and the CPython versions it has an extension for, or why not."""
    if hot is None or not hot.modules:
        return ""
    e = html.escape
    where = f"{platform.system()} {platform.machine()}"
    items = [
        f"<li><code>{e(m)}</code>: compiled for CPython {e(', '.join(tags))} ({e(where)})</li>"
        if tags
        else f"<li><code>{e(m)}</code>: Python only in this build</li>"
        for m, tags in hot.modules.items()
    ]
    problems = "".join(f"<li>{e(p)}</li>" for p in hot.problems)
    return (
        "<h2>Compiled hot modules</h2><p>The per-step code of this model is compiled ahead of time by Cython from "
        "the same Python source it ships beside the extensions (resources/):</p><ul>"
        + "".join(items)
        + "</ul>"
        + (f"<p>Not compiled, and why:</p><ul>{problems}</ul>" if problems else "")
        + "<p>On another Python, or with <code>TAILSITTER_NATIVE=0</code> in the host's environment, the same "
        "source runs as Python: the same results to the bit, slower. Each instance logs how its hot modules run "
        "when it is initialized (a warning when one runs as Python unasked).</p>"
    )


def index_html(
    spec: FmuSpec, ports: tuple[Port, ...], readme: str, digest: str, hot: PackageBuild | None = None
) -> str:
    """The FMU's ``documentation/index.html``; ``hot``: what the build compiled (:func:`native_html`)."""
    inputs = [p for p in ports if p.causality == INPUT]
    outputs = [p for p in ports if p.causality == OUTPUT]
    parameters = [p for p in ports if p.causality == PARAMETER]
    e = html.escape
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{e(spec.model_identifier)}</title>",
        "<style>body{font-family:sans-serif;max-width:70em}td,th{border:1px solid #ccc;padding:2px 6px;"
        "vertical-align:top}table{border-collapse:collapse}pre{background:#f6f6f6;padding:6px}</style>",
        "</head><body>",
        f"<h1>{e(spec.model_identifier)}</h1>",
        f"<p>{e(spec.description)}. FMI 2.0 co-simulation, tailsitter-mrac build {e(digest)}.</p>",
        f"<p>Default experiment: 0 to {spec.stop_time:g} s with a step of {spec.step_size:g} s; {e(spec.alone)}</p>",
        "<h2>How to connect it</h2><p>The closed loop of the tail-sitter, as the project's master wires it:</p>",
        f"<pre>{e(LOOP)}</pre>",
        f"<p>Inputs of {e(spec.model_identifier)} to connect:</p>",
        "<ul>"
        + "".join(f"<li><code>{e(p.name)}</code> [{e(p.unit)}]: {e(p.description)}</li>" for p in inputs)
        + "</ul>"
        if inputs
        else "<p>It has no inputs.</p>",
        "<h2>What the host must provide</h2>",
        f"<p>{e(HOST)}</p>",
        "<h2>Inputs</h2>",
        _table(inputs, True) if inputs else "<p>none</p>",
        "<h2>Outputs</h2>",
        _table(outputs, False) if outputs else "<p>none</p>",
        "<h2>Parameters</h2>",
        _table(parameters, True) if parameters else "<p>none</p>",
        native_html(hot),
        "<h2>What it computes</h2>",
        f"<pre>{e(readme)}</pre>",
        "<p>License: MIT (licenses/LICENSE.txt).</p>",
        "</body></html>",
    ]
    return "\n".join(parts) + "\n"
