# The C types of core.py (Cython's pure-Python mode): the allocator's parameters live in the core's C fields.
cimport cython
from libc.math cimport cos, isfinite, sqrt

cdef int _F_X, _F_Z, _M_Y, _THETA_CMD, _THETA, _T_UPPER, _T_LOWER, _T_HAT, _CASE, _N_IN, _N_OUT
cdef double TINY, HUGE, UP, DOWN, NAN

@cython.locals(big=double)
cpdef double norm(double a, double b) noexcept


@cython.final
cdef class AllocatorCore:
    cdef readonly double l, theta_max, t_hat, t_upper, t_lower
    cdef readonly bint full
    cdef bint bound
    cdef double[:] inp_b, out_b

    @cython.locals(err=double)
    cpdef int thrust_hat(self, double F_X, double F_Z, double theta_cmd, double theta) noexcept
    @cython.locals(m_l=double, abs_m_l=double)
    cpdef int split(self, double T_hat, double M_y, double err) noexcept
    cpdef int allocate(self, double F_X, double F_Z, double M_y, double theta_cmd, double theta) noexcept
    cpdef void outputs(self, double[:] inp, double[:] out) except *
    cpdef void bind(self, double[:] inp, double[:] out) except *
    cpdef void bound_outputs(self) except *
    @cython.locals(case=int)
    cdef void _outputs(self, double[:] inp, double[:] out) noexcept
