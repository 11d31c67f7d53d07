"""RK4 of the adaptive gains over one communication step, with the plant state, command and regressors held.

Over [t, t + h], split into n substeps of dt = h / n, classical RK4 evaluates the rates at the stage points
tau_j = t + j dt / 2, j = 0 .. 2n (start, middle and end of each substep; the end of one substep is the
start of the next). With x_p, r and pi held (zero-order hold) the reference and transient models have exact
solutions, so x_ref and e_tr are carried from stage point to stage point by the exact transitions of half a
substep, and e(tau_j), eps(tau_j) and every form the laws read there (M e, P_transient eps, (P_transient B)^T
eps, ...) follow without integrating. Only V_g (26) depends on the gains, so:

- the rates of K_hat ((8), (29); (16), (39)) are known at every stage point before integrating, and RK4 of
  them is Simpson's rule: the increment is the sum of the rates weighted by dt / 6 [1, 4, 2, 4, ..., 4, 1];
- K_g of (30), (40) moves along dK_g/dt = c(tau) V_g(K_g - K_e) O(tau), c = -2 / h_e, with O = Gamma_g e
  row^T, rank one on each block of K_g's mask. Every RK4 stage is D + s O(tau_j) (D = K_g - K_e at the
  substep's start), so V_g there is sqrt(||D||^2 + 2 s <D, O_j> + s^2 ||O_j||^2) in the inner product of
  (26): RK4 runs on those scalars, given the Gram matrix of the O_j.

The computation is the hot modules' (:mod:`.core`, :mod:`.output_core`, and :mod:`.held_core` for the barrier
rows and K_g's rank-one RK4); it is RK4 of the laws as written (:meth:`.block_laws.BlockLaws.rates`,
:meth:`.output_laws.OutputLaws.rates`) to round-off, which tests/test_native_controller.py checks. This module
holds the index structure the laws and the cores share: which states, inputs and blocks of K_g each barrier owns.
"""

from __future__ import annotations

from typing import NamedTuple


class Group(NamedTuple):
    """One barrier (66) or (68): the states it constrains, the inputs its row drives, its level kappa^2."""

    states: slice
    inputs: slice
    level: float


class Block(NamedTuple):
    """A block of K_g that moves as a whole (mask one on it), and the barrier whose (30), (40) moves it."""

    rows: slice
    columns: slice
    group: int
