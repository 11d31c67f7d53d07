# cython: boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, annotation_typing=False
"""The plant's step as native calls on flat buffers: (42)-(47), (51)-(53) in a wind, RK4 over a communication step.

A hot module (:mod:`fmus.common.native`): Cython compiles it with the types of ``core.pxd``, else it runs as
Python, to the same bits. :class:`PlantCore` holds the parameters, the state ``[x, z, vx, vz, theta, q]`` and the
wind held over the last step; :meth:`PlantCore.outputs` and :meth:`PlantCore.advance` are the FMU's two calls,
on buffers laid out as the plant's Real ports (:data:`INPUTS`, :data:`OUTPUTS`, the order of ``ports.py``).
:mod:`.dynamics` is a thin wrapper of this module (its docstring states the equations and their readings).

Order of operations (bit equality with the printed equations as :mod:`.dynamics` writes them):
``alpha = atan2(va_z + 0.0, va_x + 0.0)`` of the airspeed ``va = [vx - w_x, vz - w_z]`` (docs/design.md
section 10; ``+ 0.0`` normalises signed zeros, docs/design.md section 1.1), ``qbar_s = (rho / 2) |va|^2 S``,
``L = qbar_s (C_l0 + C_la alpha)``, ``D = qbar_s (C_d0 + C_da alpha)``, ``M_a = qbar_s l (C_m0 + C_ma alpha)``;
RK4 as :func:`fmus.common.integrate.rk4` on ``max(1, ceil(h / h_max - 1e-9))`` equal substeps.

Non-finite values: Python's ``cos`` and ``sin`` raise on an infinite argument where C's return NaN, so the
right-hand side tests its trigonometric arguments first (:func:`infinite`) and a step that meets one raises
``ValueError("math domain error")``, compiled or not, leaving the state unchanged; NaN propagates silently
in both (``atan2``, ``sin``, ``cos`` of NaN are NaN). Divisions are by m, I_y > 0, the substep count and 6.
"""

try:
    import cython
except ModuleNotFoundError:  # a host without Cython: the module runs as Python
    from ..common import pure_python as cython

if not cython.compiled:
    from math import atan2, ceil, cos, sin

#: The plant's Real inputs, in the order of ``ports.py``: the layout of :meth:`PlantCore.advance`'s buffer.
INPUTS = ("T_upper", "T_lower", "F_X", "F_Z", "M_y", "w_x", "w_z")
#: The plant's Real outputs, in the order of ``ports.py``: the layout of :meth:`PlantCore.outputs`' buffer.
OUTPUTS = ("x", "z", "vx", "vz", "theta", "q", "alpha", "gamma", "L", "D", "M_a")
#: The parameters :class:`PlantCore` reads (``dynamics.PlantParameters.constants``), in this order.
CONSTANTS = ("half_rho", "S", "l", "m", "I_y", "weight", "C_l0", "C_la", "C_d0", "C_da", "C_m0", "C_ma")
#: Entries of :meth:`PlantCore.get_state`: the state, then the held wind.
STATE = ("x", "z", "vx", "vz", "theta", "q", "w_x", "w_z")

_T_UPPER = INPUTS.index("T_upper")
_T_LOWER = INPUTS.index("T_lower")
_F_X = INPUTS.index("F_X")
_F_Z = INPUTS.index("F_Z")
_M_Y = INPUTS.index("M_y")
_W_X = INPUTS.index("w_x")
_W_Z = INPUTS.index("w_z")
_ALPHA = OUTPUTS.index("alpha")
_N_IN = len(INPUTS)
_N_OUT = len(OUTPUTS)
#: More substeps than this in one step is refused (a step of h / h_max beyond any use, or not finite).
MAX_SUBSTEPS = 2147483647.0


def angle_of_attack(va_x: float, va_z: float) -> float:
    """``alpha = atan2(va_z, va_x)`` (after (45)) of the airspeed, signed zeros normalised: 0 at rest."""
    return atan2(va_z + 0.0, va_x + 0.0)


def infinite(x: float) -> bool:
    """True for +-inf: the arguments on which Python's ``cos`` and ``sin`` raise (NaN passes: it propagates)."""
    return x - x != 0.0 and x == x


class PlantCore:
    """The plant's parameters, state and held wind, and its step; ``direct``: the 'direct-forces' actuation.

    ``constants``: :data:`CONSTANTS`; ``state``: ``[x, z, vx, vz, theta, q]``; ``wind``: ``(w_x, w_z)``, the wind
    the diagnostics use until the first step. ``h_max`` > 0 (else ValueError): the longest RK4 substep.
    """

    def __init__(self, constants, h_max: float, direct: bool, state, wind) -> None:  # noqa: ANN001
        if not h_max > 0.0:
            raise ValueError(f"maximum internal step h_max = {h_max!r} must be > 0")
        self.c = [0.0] * 12
        self.state = [0.0] * 6
        self.wind = [0.0] * 2
        self.x = [0.0] * 6
        self.y = [0.0] * 6
        self.k = [0.0] * 24
        for i in range(12):
            self.c[i] = float(constants[i])
        self.h_max = float(h_max)
        self.direct = bool(direct)
        self.fa = 0.0
        self.fb = 0.0
        self.my = 0.0
        self.inp_b = None
        self.out_b = None
        self.bound = False
        self.set_state([float(v) for v in state] + [float(wind[0]), float(wind[1])])

    def get_state(self) -> list:
        """``[x, z, vx, vz, theta, q, w_x, w_z]``: what a step changes (for FMU state)."""
        s = self.state
        return [s[0], s[1], s[2], s[3], s[4], s[5], self.wind[0], self.wind[1]]

    def set_state(self, values) -> None:  # noqa: ANN001
        """Restore :meth:`get_state`'s list."""
        if len(values) != 8:
            raise ValueError(f"a plant state has 8 entries {STATE}, not {len(values)}")
        for i in range(6):
            self.state[i] = float(values[i])
        self.wind[0] = float(values[6])
        self.wind[1] = float(values[7])

    def outputs(self, out) -> None:  # noqa: ANN001
        """Fill ``out`` (:data:`OUTPUTS`): the state, then alpha, gamma, L, D, M_a of the state in the held wind."""
        if len(out) < _N_OUT:
            raise ValueError(f"the output buffer has {len(out)} entries, not {_N_OUT}")
        self._outputs(out)

    def bind(self, inp, out) -> None:  # noqa: ANN001
        """Keep ``inp`` (:data:`INPUTS`) and ``out`` (:data:`OUTPUTS`) for :meth:`bound_outputs` and
        :meth:`bound_advance`, which then acquire no buffer per call."""
        if len(inp) < _N_IN or len(out) < _N_OUT:
            raise ValueError(f"the buffers have {len(inp)} and {len(out)} entries, not {_N_IN} and {_N_OUT}")
        self.inp_b = inp
        self.out_b = out
        self.bound = True

    def bound_outputs(self) -> None:
        """:meth:`outputs` into the buffer of :meth:`bind`."""
        if not self.bound:
            raise ValueError("no buffers are bound (PlantCore.bind)")
        self._outputs(self.out_b)

    def bound_advance(self, h: float) -> None:
        """:meth:`advance` with the inputs in the buffer of :meth:`bind`."""
        if not self.bound:
            raise ValueError("no buffers are bound (PlantCore.bind)")
        self._advance(self.inp_b, h)

    def _outputs(self, out) -> None:  # noqa: ANN001
        s = self.state
        for i in range(6):
            out[i] = s[i]
        self._aero(s[2], s[3], s[4], self.wind[0], self.wind[1], out, _ALPHA)

    def aero(self, vx: float, vz: float, theta: float, w_x: float, w_z: float, out) -> None:  # noqa: ANN001
        """alpha, gamma, L, D, M_a at ``(vx, vz, theta)`` in the wind ``(w_x, w_z)`` into ``out[0:5]`` (reads the
        parameters only: a core may serve any number of callers)."""
        if len(out) < 5:
            raise ValueError(f"the output buffer has {len(out)} entries, not 5")
        self._aero(vx, vz, theta, w_x, w_z, out, 0)

    def _aero(self, vx: float, vz: float, theta: float, w_x: float, w_z: float, out, o: int) -> None:  # noqa: ANN001
        c = self.c
        va_x = vx - w_x
        va_z = vz - w_z
        alpha = angle_of_attack(va_x, va_z)
        qbar_s = c[0] * (va_x * va_x + va_z * va_z) * c[1]
        out[o] = alpha
        out[o + 1] = theta - alpha
        out[o + 2] = qbar_s * (c[6] + c[7] * alpha)
        out[o + 3] = qbar_s * (c[8] + c[9] * alpha)
        out[o + 4] = qbar_s * c[2] * (c[10] + c[11] * alpha)

    def hold(self, a: float, b: float, m_y: float, w_x: float, w_z: float) -> None:
        """Hold the actuation and the wind: thrust sum ``a`` (``b`` unused), or with ``direct`` F_X = a, F_Z = b."""
        self.fa = float(a)
        self.fb = float(b)
        self.my = float(m_y)
        self.wind[0] = float(w_x)
        self.wind[1] = float(w_z)

    def _rhs(self, vx: float, vz: float, theta: float, q: float, o: int) -> int:
        """(42), (43), (46) with the held actuation and wind into ``k[o:o + 6]``; 1 if a cos/sin would raise."""
        c = self.c
        k = self.k
        if self.direct:
            fx = self.fa
            fz = self.fb
        else:
            if infinite(theta):
                return 1
            fx = self.fa * cos(theta)
            fz = self.fa * sin(theta)
        va_x = vx - self.wind[0]
        va_z = vz - self.wind[1]
        alpha = angle_of_attack(va_x, va_z)
        qbar_s = c[0] * (va_x * va_x + va_z * va_z) * c[1]
        lift = qbar_s * (c[6] + c[7] * alpha)
        drag = qbar_s * (c[8] + c[9] * alpha)
        m_a = qbar_s * c[2] * (c[10] + c[11] * alpha)
        gamma = theta - alpha
        if infinite(gamma):
            return 1
        sg = sin(gamma)
        cg = cos(gamma)
        k[o] = vx
        k[o + 1] = vz
        k[o + 2] = (fx - lift * sg - drag * cg) / c[3]
        k[o + 3] = (-fz + c[5] - lift * cg + drag * sg) / c[3]
        k[o + 4] = q
        k[o + 5] = (self.my - m_a) / c[4]
        return 0

    def rhs(self, vx: float, vz: float, theta: float, q: float) -> tuple:
        """``(xdot, zdot, xdd, zdd, q, thetadd)`` with the held actuation and wind (:meth:`hold`)."""
        if self._rhs(vx, vz, theta, q, 0):
            raise ValueError("math domain error")
        k = self.k
        return (k[0], k[1], k[2], k[3], k[4], k[5])

    def _integrate(self, h: float) -> int:
        """RK4 of the held right-hand side over ``h`` in equal substeps of at most h_max; commits on success."""
        r = h / self.h_max - 1e-9
        if not (-MAX_SUBSTEPS < r < MAX_SUBSTEPS):
            raise ValueError(f"a step h = {h!r} s is not a number of substeps of h_max = {self.h_max!r} s")
        n = int(ceil(r))
        if n < 1:
            n = 1
        dt = h / n
        half = 0.5 * dt
        sixth = dt / 6.0
        x = self.x
        y = self.y
        k = self.k
        for j in range(6):
            x[j] = self.state[j]
        for _ in range(n):
            if self._rhs(x[2], x[3], x[4], x[5], 0):
                raise ValueError("math domain error")
            for j in range(6):
                y[j] = x[j] + half * k[j]
            if self._rhs(y[2], y[3], y[4], y[5], 6):
                raise ValueError("math domain error")
            for j in range(6):
                y[j] = x[j] + half * k[6 + j]
            if self._rhs(y[2], y[3], y[4], y[5], 12):
                raise ValueError("math domain error")
            for j in range(6):
                y[j] = x[j] + dt * k[12 + j]
            if self._rhs(y[2], y[3], y[4], y[5], 18):
                raise ValueError("math domain error")
            for j in range(6):
                x[j] = x[j] + sixth * (k[j] + 2.0 * k[6 + j] + 2.0 * k[12 + j] + k[18 + j])
        for j in range(6):
            self.state[j] = x[j]
        return 0

    def advance(self, inp, h: float) -> None:  # noqa: ANN001
        """Advance the state by ``h`` with ``inp`` (:data:`INPUTS`) held; the wind is held for the diagnostics too.

        The thrusts act through (44), (45), (47), or with ``direct`` the forces F_X, F_Z and the moment M_y as
        given. Raises ValueError (the state unchanged, the new wind held) if the step meets an infinite angle.
        """
        if len(inp) < _N_IN:
            raise ValueError(f"the input buffer has {len(inp)} entries, not {_N_IN}")
        self._advance(inp, h)

    def _advance(self, inp, h: float) -> int:  # noqa: ANN001
        self.wind[0] = float(inp[_W_X])
        self.wind[1] = float(inp[_W_Z])
        if self.direct:
            self.fa = float(inp[_F_X])
            self.fb = float(inp[_F_Z])
            self.my = float(inp[_M_Y])
        else:
            t_u = float(inp[_T_UPPER])
            t_l = float(inp[_T_LOWER])
            self.fa = t_u + t_l
            self.fb = 0.0
            self.my = self.c[2] * (t_l - t_u)
        return self._integrate(h)
