# Types of held_core.py (Cython pure-Python mode): the .py is the definition.
cimport cython
from libc.math cimport sqrt

cdef double SLOPE
cdef int OK, VIOLATION

cdef double nonnegative(double x) noexcept


@cython.final
cdef class BarrierStep:
    cdef public int n, m, groups, blocks, stride, capacity
    cdef public bint lyapunov
    cdef int shape[18]
    cdef double levels[2]
    cdef double M[81]
    cdef double P[81]
    cdef double PB[27]
    cdef double MB[27]
    cdef double Gg[9]
    cdef double iGg[9]
    cdef double D[27]
    cdef double incr[27]
    cdef double total[3]
    cdef public double violation_h, violation_level
    cdef double[::1] work

    @cython.locals(i=int)
    cpdef void reserve(self, double[::1] work)

    cpdef int point(self, int j) noexcept

    @cython.locals(W="double[::1]", sh=cython.p_int, T=cython.p_double, Mm=cython.p_double, Pm=cython.p_double,
                   PB=cython.p_double, MB=cython.p_double, Gg=cython.p_double, levels=cython.p_double, stride=int,
                   n=int, m=int, cc=int, last=int, j=int,
                   o=int, g=int, s0=int, s1=int, j0=int, j1=int, i=int, k=int, wt=double, eMe=double, ePe=double,
                   Me=double, Pe=double, level=double, h=double, sv=double, f=double, fm=double, r=double)
    cpdef int rows(self, int points, double sixth) noexcept

    @cython.locals(W="double[::1]", sh=cython.p_int, n=int, oj=int, ol=int, r=int, total=double, b=int, ge=double,
                   rr=double, i=int, cc=int)
    cdef double gram(self, int j, int l, int g) noexcept

    @cython.locals(W="double[::1]", sh=cython.p_int, n=int, m=int, D=cython.p_double, iGg=cython.p_double,
                   incr=cython.p_double, stride=int, points=int, ed=int, hg=int,
                   j=int, o=int, cc=int, a=double, i=int, g=int, n0=double, b=int, s=double, norm=double,
                   pj=double)
    cpdef void increment(self, int substeps, double dt) noexcept

    @cython.locals(W="double[::1]", S=int, pd=int, nd=double, half=double, sixth=double, i=int, a=int, m=int, b=int,
                   oa=int, om=int, ob=int, c1=double, s=double, c2=double, Gmm=double, c3=double, c4=double,
                   da=double, dm=double, db=double, Gaa=double, Gam=double, Gab=double, Gmb=double, Gbb=double, j=int)
    cdef void rk4_rank_one(self, double n0, int g, int substeps, double dt) noexcept
