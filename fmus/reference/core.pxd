# The C types of core.py (Cython's pure-Python mode): a trajectory's kind and table live in the core's C fields.
cimport cython

cdef int _STATE_TRACKING, _STATE_TRACKING_CONTINUOUS, _STATE_TRACKING_C1, _OUTPUT_TRACKING, _CSV, _HEADER, _N_OUT

cdef void _linear(double[:] out, double x, double z, double vx, double vz) noexcept
cdef void _z_state_tracking(double t, double[:] out) noexcept
cpdef void state_tracking(double t, double[:] out) noexcept
@cython.locals(ramp=double)
cpdef void state_tracking_continuous(double t, double[:] out) noexcept
@cython.locals(x=double, vx=double, z=double, vz=double)
cpdef void output_tracking(double t, double[:] out) noexcept
@cython.locals(lo=Py_ssize_t, hi=Py_ssize_t, mid=Py_ssize_t)
cpdef Py_ssize_t bisect_right(double[:] table, Py_ssize_t o, Py_ssize_t n, double t) noexcept
@cython.locals(j=Py_ssize_t, slope=double, y=double)
cpdef double interp(double[:] table, Py_ssize_t o_t, Py_ssize_t o_y, Py_ssize_t n, double t) noexcept
@cython.locals(n=Py_ssize_t, blend=double, o_t=Py_ssize_t, o_y=Py_ssize_t, o_s=Py_ssize_t, i=Py_ssize_t, tc=double,
               s=double, acc=double, y0=double, k=Py_ssize_t)
cpdef void blended(double t, double[:] table, Py_ssize_t o, double[:] out, Py_ssize_t p) noexcept


@cython.final
cdef class ReferenceCore:
    cdef readonly int kind
    cdef double[:] table
    cdef Py_ssize_t n, o_vx, o_vz, o_ax, o_az, o_z_poly
    cdef double[:] out_b
    cdef bint bound

    @cython.locals(n=Py_ssize_t, o_t=Py_ssize_t, o_x=Py_ssize_t, o_z=Py_ssize_t, i=Py_ssize_t, dt=double)
    cdef void _csv(self, double t, double[:] out) noexcept
    @cython.locals(i=int)
    cdef void _c1(self, double t, double[:] out) noexcept
    cpdef void outputs(self, double t, double[:] out) except *
    cpdef void bind(self, double[:] out) except *
    cpdef void bound_outputs(self, double t) except *
    @cython.locals(kind=int)
    cdef void _outputs(self, double t, double[:] out) noexcept
