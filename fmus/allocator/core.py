# cython: boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, annotation_typing=False
"""The thrust realization (62)-(64) as one native call on flat buffers.

A hot module (:mod:`fmus.common.native`): Cython compiles it with the types of ``core.pxd``, else it runs as
Python, to the same bits. :class:`AllocatorCore` holds the parameters l, theta_max and the option
``large_error_thrust``; :meth:`AllocatorCore.outputs` maps the allocator's Real inputs (:data:`INPUTS`) to its
Real outputs (:data:`OUTPUTS`), in the order of ``ports.py``. :mod:`.allocation` is a thin wrapper of this
module (its docstring states the cases of (62)-(64) and why they are exclusive and complete).

``|F| = sqrt(F_X^2 + F_Z^2)`` (:func:`norm`) is written out, not ``math.hypot``: CPython's hypot is its own
algorithm, not C's, and the two differ in the last bit on some inputs. Inputs are checked finite first (else
NaN thrusts and case 0); divisions are by l > 0 and by cos(e) > 0 (|e| < theta_max < pi/2).
"""

try:
    import cython
except ModuleNotFoundError:  # a host without Cython: the module runs as Python
    from ..common import pure_python as cython

if not cython.compiled:
    from math import cos, isfinite, sqrt

#: The allocator's Real inputs, in the order of ``ports.py``: the layout of :meth:`AllocatorCore.outputs`' ``inp``.
INPUTS = ("F_X", "F_Z", "M_y", "theta_cmd", "theta")
#: The allocator's Real outputs, in the order of ``ports.py``: the layout of :meth:`AllocatorCore.outputs`' ``out``.
OUTPUTS = ("T_upper", "T_lower", "T_hat", "case_63")

_F_X = INPUTS.index("F_X")
_F_Z = INPUTS.index("F_Z")
_M_Y = INPUTS.index("M_y")
_THETA_CMD = INPUTS.index("theta_cmd")
_THETA = INPUTS.index("theta")
_T_UPPER = OUTPUTS.index("T_upper")
_T_LOWER = OUTPUTS.index("T_lower")
_T_HAT = OUTPUTS.index("T_hat")
_CASE = OUTPUTS.index("case_63")
_N_IN = len(INPUTS)
_N_OUT = len(OUTPUTS)
#: Squares of magnitudes in [TINY, HUGE] neither overflow nor lose bits to underflow (2^-480, 2^480).
TINY = 3.2033329522929615e-145
HUGE = 3.1217485503159922e144
#: 2^600 and 2^-600: exact rescalings of magnitudes outside [TINY, HUGE].
UP = 4.149515568880993e180
DOWN = 2.409919865102884e-181
NAN = float("nan")


def norm(a: float, b: float) -> float:
    """``sqrt(a a + b b)``, rescaled by a power of two (exact) when a square would overflow or underflow.

    Within [2^-480, 2^480] it is that expression itself, which is within an ulp of CPython's ``math.hypot``;
    outside, the same expression of the rescaled magnitudes, so that |F| neither overflows nor vanishes.
    NaN if either is NaN, inf if either is infinite and neither NaN (hypot: inf if either is infinite).
    """
    a = abs(a)
    b = abs(b)
    big = a if a > b else b
    if big > HUGE:
        a = a * DOWN
        b = b * DOWN
        return sqrt(a * a + b * b) * UP
    if big < TINY and big != 0.0:
        a = a * UP
        b = b * UP
        return sqrt(a * a + b * b) * DOWN
    return sqrt(a * a + b * b)


class AllocatorCore:
    """(62)-(64) with the arm ``l`` > 0, the threshold ``theta_max`` in [0, pi/2) and ``full``: the reading
    ``large_error_thrust = "full"`` of cases 4 and 5 (else "moment-only", (63)/(64) as printed).

    :meth:`thrust_hat` and :meth:`split` are the two halves; their results stay in :attr:`t_hat`,
    :attr:`t_upper`, :attr:`t_lower`.
    """

    def __init__(self, l: float, theta_max: float, full: bool) -> None:  # noqa: E741 - the paper's l
        self.l = float(l)
        self.theta_max = float(theta_max)
        self.full = bool(full)
        self.t_hat = 0.0
        self.t_upper = 0.0
        self.t_lower = 0.0
        self.inp_b = None
        self.out_b = None
        self.bound = False

    def thrust_hat(self, F_X: float, F_Z: float, theta_cmd: float, theta: float) -> int:  # noqa: N803
        """T_hat of (62) into :attr:`t_hat`; returns the case of (62) that applied (1, 2 or 3)."""
        err = theta_cmd - theta
        if abs(err) < self.theta_max:
            if F_Z >= 0.0:
                self.t_hat = norm(F_X, F_Z) / cos(err)
                return 1
            self.t_hat = abs(F_X) / cos(err)
            return 2
        self.t_hat = norm(F_X, F_Z)
        return 3

    def split(self, T_hat: float, M_y: float, err: float) -> int:  # noqa: N803
        """T_upper, T_lower of (63), (64) into :attr:`t_upper`, :attr:`t_lower`; returns the row (1..5)."""
        m_l = M_y / self.l
        abs_m_l = abs(m_l)
        if T_hat < abs_m_l:
            if M_y > 0.0:
                self.t_upper = 0.0
                self.t_lower = m_l
                return 1
            self.t_upper = -m_l
            self.t_lower = 0.0
            return 2
        if abs(err) <= self.theta_max:
            self.t_upper = 0.5 * T_hat - 0.5 * m_l
            self.t_lower = 0.5 * T_hat + 0.5 * m_l
            return 3
        if self.full:
            if err > self.theta_max:
                self.t_upper = 0.5 * T_hat - 0.5 * abs_m_l
                self.t_lower = 0.5 * T_hat + 0.5 * abs_m_l
                return 4
            self.t_upper = 0.5 * T_hat + 0.5 * abs_m_l
            self.t_lower = 0.5 * T_hat - 0.5 * abs_m_l
            return 5
        if err > self.theta_max:
            self.t_upper = 0.0
            self.t_lower = abs_m_l
            return 4
        self.t_upper = abs_m_l
        self.t_lower = 0.0
        return 5

    def allocate(self, F_X: float, F_Z: float, M_y: float, theta_cmd: float, theta: float) -> int:  # noqa: N803
        """(62)-(64) into :attr:`t_upper`, :attr:`t_lower`, :attr:`t_hat`; returns the row of (63)/(64), or 0
        (and NaN thrusts) if an input is not finite."""
        if not (isfinite(F_X) and isfinite(F_Z) and isfinite(M_y) and isfinite(theta_cmd) and isfinite(theta)):
            self.t_upper = NAN
            self.t_lower = NAN
            self.t_hat = NAN
            return 0
        self.thrust_hat(F_X, F_Z, theta_cmd, theta)
        return self.split(self.t_hat, M_y, theta_cmd - theta)

    def outputs(self, inp, out) -> None:  # noqa: ANN001
        """Fill ``out`` (:data:`OUTPUTS`; the case as a float) from ``inp`` (:data:`INPUTS`)."""
        if len(inp) < _N_IN or len(out) < _N_OUT:
            raise ValueError(f"the buffers have {len(inp)} and {len(out)} entries, not {_N_IN} and {_N_OUT}")
        self._outputs(inp, out)

    def bind(self, inp, out) -> None:  # noqa: ANN001
        """Keep ``inp`` and ``out`` for :meth:`bound_outputs`, which then acquires no buffer per call."""
        if len(inp) < _N_IN or len(out) < _N_OUT:
            raise ValueError(f"the buffers have {len(inp)} and {len(out)} entries, not {_N_IN} and {_N_OUT}")
        self.inp_b = inp
        self.out_b = out
        self.bound = True

    def bound_outputs(self) -> None:
        """:meth:`outputs` of the buffers of :meth:`bind`."""
        if not self.bound:
            raise ValueError("no buffers are bound (AllocatorCore.bind)")
        self._outputs(self.inp_b, self.out_b)

    def _outputs(self, inp, out) -> None:  # noqa: ANN001
        case = self.allocate(
            float(inp[_F_X]), float(inp[_F_Z]), float(inp[_M_Y]), float(inp[_THETA_CMD]), float(inp[_THETA])
        )
        out[_T_UPPER] = self.t_upper
        out[_T_LOWER] = self.t_lower
        out[_T_HAT] = self.t_hat
        out[_CASE] = float(case)
