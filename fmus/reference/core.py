# cython: boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, annotation_typing=False
"""The reference trajectories (65), (67), their readings and a CSV table as one native call on flat buffers.

A hot module (:mod:`fmus.common.native`): Cython compiles it with the types of ``core.pxd``, else it runs as
Python, to the same bits. :class:`ReferenceCore` holds which trajectory it is and its table;
:meth:`ReferenceCore.outputs` fills the Reference's Real outputs (:data:`OUTPUTS`, the order of ``ports.py``)
at a time t. :mod:`.trajectories` is a thin wrapper of this module (its docstring states each trajectory and
its readings). A sample is written as ``out[0:6] = x, z, vx, vz, ax, az``.

Tables (flat buffers of doubles, built once by :func:`polyline_table` and :func:`csv_table`):

- a blended polyline (:func:`blended`): ``[n, blend, t_0..t_n-1, y_0..y_n-1, s_0..s_n]``, the knots and the
  slope of each segment (``s_0 = s_n = 0``: constant before the first and after the last knot);
- the C1 reading of (65): the x polyline, then the z polyline (:func:`c1_table`);
- a CSV table: ``[n, o_vx, o_vz, o_ax, o_az, time (n), x (n), z (n), the optional columns present (n each)]``,
  ``o_*`` the offset of an optional column, or -1. Positions are interpolated as ``numpy.interp`` does
  (:func:`interp`, to the bit), segments found as ``bisect.bisect_right`` finds them (:func:`bisect_right`).

Non-finite t: the analytic trajectories compare t, so NaN falls in their last branch; interpolation gives NaN
as numpy does. Divisions are by blend durations and by the differences of strictly increasing times.
"""

#: The Reference's Real outputs, in the order of ``ports.py``: the layout of :meth:`ReferenceCore.outputs`.
OUTPUTS = ("x_user", "z_user", "vx_user", "vz_user", "ax_user", "az_user")
#: Kinds of trajectory (:class:`ReferenceCore`), in the order of the FMU's Enumeration ``trajectory``.
STATE_TRACKING, STATE_TRACKING_CONTINUOUS, STATE_TRACKING_C1, OUTPUT_TRACKING, CSV = range(5)
#: The optional CSV columns, in the order of their offsets in a CSV table.
CSV_OPTIONAL = ("vx_user", "vz_user", "ax_user", "az_user")
#: Entries before the columns of a CSV table: n and the four offsets.
CSV_HEADER = 5
# The same, as C integers when compiled.
_STATE_TRACKING = STATE_TRACKING
_STATE_TRACKING_CONTINUOUS = STATE_TRACKING_CONTINUOUS
_STATE_TRACKING_C1 = STATE_TRACKING_C1
_OUTPUT_TRACKING = OUTPUT_TRACKING
_CSV = CSV
_HEADER = CSV_HEADER

#: Time at which the continuous reading of (65) reaches 110 m.
T_SATURATION_CONTINUOUS = 2.5 + 110.0 / 4.9
#: Blend durations of the C1 reading [s]: the x corners last as long as the repeated branch [2.5, 5) of (65);
#: the z corners last 1 s.
BLEND_X = 2.5
BLEND_Z = 1.0
#: Knots of the continuous reading of (65), which the C1 reading blends.
KNOTS_X = ((2.5, 0.0), (T_SATURATION_CONTINUOUS, 110.0))
KNOTS_Z = ((0.0, 0.0), (5.0, -2.0), (42.0, -2.0), (45.0, 0.0))
_N_OUT = len(OUTPUTS)


def _linear(out, x: float, z: float, vx: float, vz: float) -> None:  # noqa: ANN001
    """A piecewise-linear sample (zero accelerations); ``+ 0.0`` turns ``-0.0`` (e.g. ``-0.4 * 0``) into 0."""
    out[0] = x + 0.0
    out[1] = z + 0.0
    out[2] = vx + 0.0
    out[3] = vz + 0.0
    out[4] = 0.0
    out[5] = 0.0


def _z_state_tracking(t: float, out) -> None:  # noqa: ANN001
    """``z_user``, ``d z_user / dt`` of (65) into ``out[1]``, ``out[3]``."""
    if t < 0.0:
        out[1] = 0.0
        out[3] = 0.0
    elif t < 5.0:
        out[1] = -0.4 * t
        out[3] = -0.4
    elif t < 42.0:
        out[1] = -2.0
        out[3] = 0.0
    elif t < 45.0:
        out[1] = -2.0 + 2.0 * (t - 42.0) / 3.0
        out[3] = 2.0 / 3.0
    else:
        out[1] = 0.0
        out[3] = 0.0


def state_tracking(t: float, out) -> None:  # noqa: ANN001
    """(65) as printed (jumps of ``x_user`` at t = 2.5 s and 25 s) into ``out[0:6]``."""
    _z_state_tracking(t, out)
    if 2.5 <= t < 25.0:
        _linear(out, 4.9 * t, out[1], 4.9, out[3])
    elif t >= 25.0:
        _linear(out, 110.0, out[1], 0.0, out[3])
    else:
        _linear(out, 0.0, out[1], 0.0, out[3])


def state_tracking_continuous(t: float, out) -> None:  # noqa: ANN001
    """The continuous reading of (65), ``x_user = min(4.9 (t - 2.5), 110)`` for t >= 2.5 s, into ``out[0:6]``."""
    _z_state_tracking(t, out)
    if t < 2.5:
        _linear(out, 0.0, out[1], 0.0, out[3])
    else:
        ramp = 4.9 * (t - 2.5)
        if ramp < 110.0:
            _linear(out, ramp, out[1], 4.9, out[3])
        else:
            _linear(out, 110.0, out[1], 0.0, out[3])


def output_tracking(t: float, out) -> None:  # noqa: ANN001
    """(67) as printed (steps of ``z_user`` at t = 10 s and of ``x_user`` at t = 30 s) into ``out[0:6]``."""
    if t < 30.0:
        x = 0.0
        vx = 0.0
    elif t < 32.0:
        x = 13.0
        vx = 0.0
    elif t < 52.0:
        x = 13.0 + 10.0 * (t - 32.0)
        vx = 10.0
    else:
        x = 213.0
        vx = 0.0
    if t < 10.0:
        z = 0.0
        vz = 0.0
    elif t < 72.0:
        z = -4.0
        vz = 0.0
    elif t < 82.0:
        z = -4.0 + 0.4 * (t - 72.0)
        vz = 0.4
    else:
        z = 0.0
        vz = 0.0
    _linear(out, x, z, vx, vz)


def bisect_right(table, o: int, n: int, t: float) -> int:  # noqa: ANN001
    """``bisect.bisect_right`` of ``t`` in ``table[o:o + n]`` (sorted): how many entries are <= t (all for NaN)."""
    lo = 0
    hi = n
    while lo < hi:
        mid = (lo + hi) // 2
        if t < table[o + mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


def interp(table, o_t: int, o_y: int, n: int, t: float) -> float:  # noqa: ANN001
    """``numpy.interp(t, table[o_t:o_t + n], table[o_y:o_y + n])`` (strictly increasing times), to the bit.

    The end values outside the range and at the last time, the node's value at a node, else
    ``slope (t - t_j) + y_j`` (from the other end if that is NaN), NaN for NaN t (for n > 1), as numpy computes.
    """
    if n == 1:
        return table[o_y]
    if t != t:
        return t
    if t < table[o_t]:
        return table[o_y]
    j = bisect_right(table, o_t, n, t) - 1
    if j >= n - 1:
        return table[o_y + n - 1]
    if table[o_t + j] == t:
        return table[o_y + j]
    slope = (table[o_y + j + 1] - table[o_y + j]) / (table[o_t + j + 1] - table[o_t + j])
    y = slope * (t - table[o_t + j]) + table[o_y + j]
    if y != y:
        y = slope * (t - table[o_t + j + 1]) + table[o_y + j + 1]
        if y != y and table[o_y + j] == table[o_y + j + 1]:
            y = table[o_y + j]
    return y


def blended(t: float, table, o: int, out, p: int) -> None:  # noqa: ANN001
    """``y, dy/dt, d2y/dt2`` of the blended polyline ``table[o:]`` (:func:`polyline_table`) into ``out[p]``,
    ``out[p + 2]``, ``out[p + 4]`` (one axis of a sample).

    The polyline is constant before the first and after the last knot. Each corner at ``t_i > 0`` is replaced,
    on ``[t_i - blend/2, t_i + blend/2]``, by the parabola tangent to both segments (constant acceleration equal
    to the change of slope divided by ``blend``); a corner at ``t = 0`` is kept, since the trajectory starts
    there. The result is continuously differentiable.
    """
    n = int(table[o])
    blend = table[o + 1]
    o_t = o + 2
    o_y = o_t + n
    o_s = o_y + n
    for i in range(n):
        tc = table[o_t + i]
        s = t - (tc - blend / 2.0)
        if tc > 0.0 and 0.0 <= s < blend:
            acc = (table[o_s + i + 1] - table[o_s + i]) / blend
            y0 = table[o_y + i] - table[o_s + i] * blend / 2.0
            out[p] = y0 + table[o_s + i] * s + 0.5 * acc * s * s
            out[p + 2] = table[o_s + i] + acc * s
            out[p + 4] = acc
            return
    k = bisect_right(table, o_t, n, t)
    if k == 0:
        out[p] = table[o_y]
        out[p + 2] = 0.0
        out[p + 4] = 0.0
    elif k == n:
        out[p] = table[o_y + n - 1]
        out[p + 2] = 0.0
        out[p + 4] = 0.0
    else:
        out[p] = table[o_y + k - 1] + table[o_s + k] * (t - table[o_t + k - 1])
        out[p + 2] = table[o_s + k]
        out[p + 4] = 0.0


def polyline_table(knots, blend: float) -> list:  # noqa: ANN001
    """The table of :func:`blended` for ``knots`` ((t_i, y_i), t strictly increasing) and ``blend`` [s]."""
    ts = [float(k[0]) for k in knots]
    ys = [float(k[1]) for k in knots]
    slopes = [0.0] + [(ys[i + 1] - ys[i]) / (ts[i + 1] - ts[i]) for i in range(len(ts) - 1)] + [0.0]
    return [float(len(ts)), float(blend), *ts, *ys, *slopes]


def c1_table() -> list:
    """The table of the C1 reading of (65): its x polyline (:data:`KNOTS_X`), then its z polyline."""
    return polyline_table(KNOTS_X, BLEND_X) + polyline_table(KNOTS_Z, BLEND_Z)


def csv_table(time, x, z, optional) -> list:  # noqa: ANN001
    """The table of a CSV trajectory: columns ``time`` (strictly increasing), ``x``, ``z`` of one length, and
    ``optional``: a mapping of the names of :data:`CSV_OPTIONAL` present to their columns."""
    n = len(time)
    offsets = []
    columns = [float(v) for v in time] + [float(v) for v in x] + [float(v) for v in z]
    for name in CSV_OPTIONAL:
        if name in optional:
            offsets.append(float(_HEADER + len(columns)))
            columns += [float(v) for v in optional[name]]
        else:
            offsets.append(-1.0)
    return [float(n), *offsets, *columns]


class ReferenceCore:
    """The trajectory ``kind`` (:data:`STATE_TRACKING` ... :data:`CSV`) with its ``table``: :func:`c1_table` for
    the C1 reading, :func:`csv_table` for a CSV file, any buffer (unread) for the others."""

    def __init__(self, kind: int, table) -> None:  # noqa: ANN001
        if not 0 <= kind <= _CSV:
            raise ValueError(f"no trajectory of kind {kind!r}")
        self.kind = kind
        self.table = table
        self.n = 0
        self.o_vx = -1
        self.o_vz = -1
        self.o_ax = -1
        self.o_az = -1
        self.o_z_poly = 0
        self.out_b = None
        self.bound = False
        if kind == _CSV:
            self.n = int(table[0])
            self.o_vx = int(table[1])
            self.o_vz = int(table[2])
            self.o_ax = int(table[3])
            self.o_az = int(table[4])
        elif kind == _STATE_TRACKING_C1:
            self.o_z_poly = 3 + 3 * int(table[0])

    def _csv(self, t: float, out) -> None:  # noqa: ANN001
        """The CSV table: positions interpolated, velocities the segment's slope, or the columns given."""
        table = self.table
        n = self.n
        o_t = _HEADER
        o_x = o_t + n
        o_z = o_x + n
        out[0] = interp(table, o_t, o_x, n, t)
        out[1] = interp(table, o_t, o_z, n, t)
        i = bisect_right(table, o_t, n, t) - 1
        if 0 <= i < n - 1:
            dt = table[o_t + i + 1] - table[o_t + i]
            out[2] = (table[o_x + i + 1] - table[o_x + i]) / dt
            out[3] = (table[o_z + i + 1] - table[o_z + i]) / dt
        else:
            out[2] = 0.0
            out[3] = 0.0
        out[4] = 0.0
        out[5] = 0.0
        if self.o_vx >= 0:
            out[2] = interp(table, o_t, self.o_vx, n, t)
        if self.o_vz >= 0:
            out[3] = interp(table, o_t, self.o_vz, n, t)
        if self.o_ax >= 0:
            out[4] = interp(table, o_t, self.o_ax, n, t)
        if self.o_az >= 0:
            out[5] = interp(table, o_t, self.o_az, n, t)

    def outputs(self, t: float, out) -> None:  # noqa: ANN001
        """Fill ``out`` (:data:`OUTPUTS`) with the trajectory at time ``t`` [s]; t < 0 holds the t = 0 value."""
        if len(out) < _N_OUT:
            raise ValueError(f"the output buffer has {len(out)} entries, not {_N_OUT}")
        self._outputs(t, out)

    def bind(self, out) -> None:  # noqa: ANN001
        """Keep ``out`` for :meth:`bound_outputs`, which then acquires no buffer per call."""
        if len(out) < _N_OUT:
            raise ValueError(f"the output buffer has {len(out)} entries, not {_N_OUT}")
        self.out_b = out
        self.bound = True

    def bound_outputs(self, t: float) -> None:
        """:meth:`outputs` into the buffer of :meth:`bind`."""
        if not self.bound:
            raise ValueError("no buffer is bound (ReferenceCore.bind)")
        self._outputs(t, self.out_b)

    def _outputs(self, t: float, out) -> None:  # noqa: ANN001
        kind = self.kind
        if kind == _STATE_TRACKING:
            state_tracking(t, out)
        elif kind == _STATE_TRACKING_CONTINUOUS:
            state_tracking_continuous(t, out)
        elif kind == _OUTPUT_TRACKING:
            output_tracking(t, out)
        elif kind == _CSV:
            self._csv(t, out)
        else:
            self._c1(t, out)

    def _c1(self, t: float, out) -> None:  # noqa: ANN001
        """The C1 reading of (65): the continuous reading's polylines, blended (:func:`blended`); 0 for t < 0."""
        if t < 0.0:
            for i in range(6):
                out[i] = 0.0
            return
        blended(t, self.table, 0, out, 0)
        blended(t, self.table, self.o_z_poly, out, 1)
        for i in range(6):
            out[i] = out[i] + 0.0
