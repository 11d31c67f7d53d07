# The C types of core.py (Cython's pure-Python mode): the plant's state and parameters live in C arrays.
cimport cython
from libc.math cimport atan2, ceil, cos, sin

cdef int _T_UPPER, _T_LOWER, _F_X, _F_Z, _M_Y, _W_X, _W_Z, _ALPHA, _N_IN, _N_OUT
cdef double MAX_SUBSTEPS

cpdef double angle_of_attack(double va_x, double va_z) noexcept
cpdef bint infinite(double x) noexcept


@cython.final
cdef class PlantCore:
    cdef double c[12]
    cdef double state[6]
    cdef double wind[2]
    cdef double x[6]
    cdef double y[6]
    cdef double k[24]
    cdef double h_max, fa, fb, my
    cdef bint direct, bound
    cdef double[:] inp_b, out_b

    cpdef list get_state(self)
    @cython.locals(i=int)
    cpdef void set_state(self, values) except *
    cpdef void outputs(self, double[:] out) except *
    cpdef void bind(self, double[:] inp, double[:] out) except *
    cpdef void bound_outputs(self) except *
    cpdef void bound_advance(self, double h) except *
    @cython.locals(s='double *', i=int)
    cdef void _outputs(self, double[:] out) noexcept
    cpdef void aero(self, double vx, double vz, double theta, double w_x, double w_z, double[:] out) except *
    @cython.locals(c='double *', va_x=double, va_z=double, alpha=double, qbar_s=double)
    cdef void _aero(self, double vx, double vz, double theta, double w_x, double w_z, double[:] out, int o) noexcept
    cpdef void hold(self, double a, double b, double m_y, double w_x, double w_z)
    @cython.locals(c='double *', k='double *', fx=double, fz=double, va_x=double, va_z=double, alpha=double,
                   qbar_s=double, lift=double, drag=double, m_a=double, gamma=double, sg=double, cg=double)
    cdef int _rhs(self, double vx, double vz, double theta, double q, int o) noexcept
    @cython.locals(k='double *')
    cpdef tuple rhs(self, double vx, double vz, double theta, double q)
    @cython.locals(r=double, n=long, dt=double, half=double, sixth=double, x='double *', y='double *',
                   k='double *', j=int)
    cdef int _integrate(self, double h) except -1
    cpdef void advance(self, double[:] inp, double h) except *
    @cython.locals(t_u=double, t_l=double)
    cdef int _advance(self, double[:] inp, double h) except -1
