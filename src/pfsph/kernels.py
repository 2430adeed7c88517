"""SPH smoothing kernels W(r, h) with compact support radius h (W = 0 for r >= h).

* Wendland C2 (paper Eq. 8, corrected in SPEC.md §1): the paper prints the constant
  21/(2 pi h^3) = 168/(16 pi h^3) with the polynomial (1 - q)^3, which does not
  integrate to one; the Wendland C2 polynomial that belongs to that constant is
  (1 - q)^4 (1 + 4 q).
* Lucy (the kernel of LAMMPS' ``sph/taitwater/morris`` pressure and viscosity):
  W = 105/(16 pi h^3) (1 + 3 q) (1 - q)^3.  (LAMMPS' ``sph/rhosum`` density sum uses
  a quartic kernel instead, 3465/(512 pi h^3) (1 - q^2)^4; see pfsph.lammps.deck.)

Both are normalised, int W dV = 1 (Eq. 6), which the tests check.  Kernels are
selected by an integer id so that the compiled loops branch on a loop invariant.
"""
from __future__ import annotations

import math

from numba import njit

WENDLAND_C2 = 0
LUCY = 1
KERNEL_IDS = {"wendland_c2": WENDLAND_C2, "lucy": LUCY}

_WENDLAND_NORM = 21.0 / (2.0 * math.pi)
_LUCY_NORM = 105.0 / (16.0 * math.pi)


def kernel_id(name: str) -> int:
    """Integer id of the kernel called ``name`` (``wendland_c2`` or ``lucy``)."""
    try:
        return KERNEL_IDS[name]
    except KeyError:
        raise ValueError(f"unknown kernel {name!r}; allowed: {', '.join(KERNEL_IDS)}") from None


@njit(cache=True, inline="always")
def kernel_value(r, support_radius, kind):
    """W(r, h) of Eq. 8 (``kind`` = WENDLAND_C2) or Lucy (``kind`` = LUCY), in 1/m^3."""
    q = r / support_radius
    if q >= 1.0:
        return 0.0
    h3 = support_radius * support_radius * support_radius
    omq = 1.0 - q
    if kind == WENDLAND_C2:
        omq2 = omq * omq
        return _WENDLAND_NORM / h3 * omq2 * omq2 * (1.0 + 4.0 * q)
    return _LUCY_NORM / h3 * (1.0 + 3.0 * q) * omq * omq * omq


@njit(cache=True, inline="always")
def kernel_derivative(r, support_radius, kind):
    """dW/dr (<= 0) of the kernel ``kind``, in 1/m^4; used in Eq. 9."""
    q = r / support_radius
    if q >= 1.0:
        return 0.0
    h4 = support_radius * support_radius * support_radius * support_radius
    omq = 1.0 - q
    if kind == WENDLAND_C2:
        # d/dq [(1-q)^4 (1+4q)] = -20 q (1-q)^3
        return -20.0 * _WENDLAND_NORM / h4 * q * omq * omq * omq
    # d/dq [(1+3q)(1-q)^3] = -12 q (1-q)^2
    return -12.0 * _LUCY_NORM / h4 * q * omq * omq


# ---- forms for the hot loops: constants hoisted, no division per pair -------------
@njit(cache=True)
def value_factor(support_radius, kind):
    """Constant C with W(r) = C * kernel_shape(q)."""
    norm = _WENDLAND_NORM if kind == WENDLAND_C2 else _LUCY_NORM
    return norm / support_radius**3


@njit(cache=True)
def gradient_factor(support_radius, kind):
    """Constant G with (dW/dr) / r = G * kernel_gradient_shape(q)."""
    if kind == WENDLAND_C2:
        return -20.0 * _WENDLAND_NORM / support_radius**5
    return -12.0 * _LUCY_NORM / support_radius**5


@njit(cache=True, inline="always")
def kernel_shape(q, kind):
    """W / C for q = r/h < 1: (1-q)^4 (1+4q) (Wendland C2) or (1+3q)(1-q)^3 (Lucy)."""
    omq = 1.0 - q
    if kind == WENDLAND_C2:
        omq2 = omq * omq
        return omq2 * omq2 * (1.0 + 4.0 * q)
    return (1.0 + 3.0 * q) * omq * omq * omq


@njit(cache=True, inline="always")
def kernel_gradient_shape(q, kind):
    """((dW/dr)/r) / G for q < 1: (1-q)^3 (Wendland C2) or (1-q)^2 (Lucy)."""
    omq = 1.0 - q
    if kind == WENDLAND_C2:
        return omq * omq * omq
    return omq * omq
