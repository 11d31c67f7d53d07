# Types of core.py (Cython pure-Python mode): the .py is the definition.
cimport cython
from libc.math cimport atan2, cos, sin, sqrt

from .held_core cimport BarrierStep

cdef double SLOPE, HALF_PI, LARGEST
cdef int N_OUT, N_HELD, SLOTS, SLOT
cdef int OK, VIOLATION, NOT_HOLDING, BAD_STEP, NO_TRANSITION, NO_ROOM, NOT_BOUND

@cython.locals(dz=double)
cpdef int command_pitch_branch(double F_X, double F_Z, double weight, double eps_X, double eps_Z) noexcept

cpdef double pitch_of_branch(int branch, double F_X, double F_Z) noexcept


@cython.final
cdef class StateCore:
    cdef public bint pp, advanced, holding
    cdef public int groups, next_slot
    cdef public double t
    cdef double c[26]
    cdef double mats[88]
    cdef public BarrierStep barrier
    cdef double cache[368]
    cdef double state[78]
    cdef double hold[25]
    cdef double err[6]
    cdef double zeta[24]
    cdef double total[3]
    cdef public bint bound
    cdef double[:] bound_inp
    cdef double[:] bound_out

    @cython.locals(base=int, i=int)
    cpdef void install(self, double h, int n, double[:] Phi, double[:] Gam, double[:] Phi_tr)

    @cython.locals(i=int)
    cpdef void assign(self, StateCore other) noexcept

    @cython.locals(s=int)
    cpdef void forget(self) noexcept

    @cython.locals(S=cython.p_double, i=int)
    cpdef void load(self, double[:] zeta, double[:] k)

    @cython.locals(S=cython.p_double, i=int)
    cpdef void save(self, double[:] zeta, double[:] k)

    @cython.locals(i=int)
    cpdef void held(self, double[:] out)

    @cython.locals(S=cython.p_double, s=double, i=int)
    cpdef double k_norm(self) noexcept

    @cython.locals(c=cython.p_double, M=cython.p_double, K=cython.p_double, e=cython.p_double, H=cython.p_double,
                   x=double, z=double, vx=double, vz=double, theta=double, q=double, i=int, k=int, lo=int,
                   alpha=double, gamma=double, v2=double, qd=double, L_hat=double, D_hat=double, M_hat=double,
                   r2=double, r3=double, co=double, cg=double, sg=double, u1=double, u2=double, ge1=double,
                   F_X=double, F_Z=double, branch=int, theta_cmd=double, r1=double, ci=double, u_in=double,
                   M_y=double, eMe=double, inner=double, outer=double, Me=double, Mb=double, h_in=double,
                   h_out=double, h_e=double)
    cpdef int outputs(self, double[:] inp, double[:] out) noexcept

    cpdef void bind(self, double[:] inp, double[:] out)

    cpdef int evaluate(self) noexcept

    @cython.locals(base=int, s=int, n=int, points=int, bs=BarrierStep, pp=bint, stride=int, dt=double, sixth=double, C=cython.p_double,
                   S=cython.p_double, H=cython.p_double, mt=cython.p_double, Z=cython.p_double, T=cython.p_double,
                   W="double[::1]", i=int, j=int, k=int, cur=int, prev=int, a=double, b=double, o=int, wt=double,
                   cc=int, f=double)
    cpdef int advance(self, double t, double h) noexcept
