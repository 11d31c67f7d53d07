# Types of output_core.py (Cython pure-Python mode): the .py is the definition.
cimport cython
from libc.math cimport atan2, cos, sin, sqrt

from .held_core cimport BarrierStep

cdef int N_OUT, SLOTS, SLOT
cdef double HALF_PI, LARGEST
cdef int OK, VIOLATION, NOT_HOLDING, BAD_STEP, NO_TRANSITION, NO_ROOM, NOT_BOUND

@cython.locals(dz=double)
cpdef int branch_of(double F_X, double F_Z, double weight, double eps_X, double eps_Z) noexcept


@cython.final
cdef class OutputCore:
    cdef public bint pp, feed, fixed_theta, advanced, holding
    cdef public int next_slot
    cdef public double t
    cdef double c[17]
    cdef double mats[196]
    cdef public BarrierStep barrier
    cdef double cache[764]
    cdef double state[84]
    cdef double hold[22]
    cdef double xa[9]
    cdef double err[9]
    cdef double zeta[36]
    cdef double total[3]
    cdef public bint bound
    cdef double[:] bound_inp
    cdef double[:] bound_out

    @cython.locals(base=int, i=int)
    cpdef void install(self, double h, int n, double[:] Phi, double[:] Gam, double[:] Phi_tr)

    @cython.locals(i=int)
    cpdef void assign(self, OutputCore other) noexcept

    @cython.locals(s=int)
    cpdef void forget(self) noexcept

    @cython.locals(i=int)
    cpdef void load(self, double[:] state)

    @cython.locals(i=int)
    cpdef void save(self, double[:] state)

    @cython.locals(i=int)
    cpdef void held(self, double[:] out)

    @cython.locals(S=cython.p_double, mt=cython.p_double, X=cython.p_double, i=int, k=int, f=double)
    cdef void augment(self, double* xp) noexcept

    @cython.locals(c=cython.p_double, mt=cython.p_double, S=cython.p_double, K=cython.p_double, H=cython.p_double,
                   X=cython.p_double, e=cython.p_double, x=double, z=double, vx=double, vz=double, theta=double,
                   q=double, alpha=double, gamma=double, v2=double, qd=double, L_hat=double, D_hat=double,
                   M_hat=double, i=int, k=int, a=double, ci=double, co=double, cg=double, sg=double, u0=double,
                   u1=double, u2=double, g0=double, g1=double, g2=double, F_X=double, F_Z=double, branch=int,
                   theta_cmd=double, M_y=double, eMe=double, inner=double, outer=double, Me=double, Mb=double,
                   kn=double)
    cpdef int outputs(self, double[:] inp, double[:] out) noexcept

    cpdef void bind(self, double[:] inp, double[:] out)

    cpdef int evaluate(self) noexcept

    @cython.locals(base=int, s=int, n=int, points=int, bs=BarrierStep, pp=bint, stride=int, dt=double, sixth=double, C=cython.p_double,
                   S=cython.p_double, H=cython.p_double, mt=cython.p_double, X=cython.p_double, Z=cython.p_double,
                   T=cython.p_double, E=cython.p_double, sign=double, W="double[::1]", i=int, j=int, k=int, cur=int,
                   prev=int, a=double, b=double,
                   tau=double, o=int, wt=double, xi=double, ei=double, cc=int, f=double, g=double)
    cpdef int advance(self, double t, double h) noexcept
