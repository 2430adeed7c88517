"""SPH smoothing kernels W(r, h) with compact support radius h (W = 0 for r >= h).

* Wendland C2 (paper Eq. 8, corrected in SPEC.md §1): the paper prints the constant
  21/(2 pi h^3) = 168/(16 pi h^3) with the polynomial (1 - q)^3, which does not
  integrate to one; the Wendland C2 polynomial that belongs to that constant is
  (1 - q)^4 (1 + 4 q).
* Lucy (the kernel of LAMMPS' ``sph/taitwater/morris`` pressure and viscosity):
  W = 105/(16 pi h^3) (1 + 3 q) (1 - q)^3.
* Quartic ("quadric" in LAMMPS' source): W = 3465/(512 pi h^3) (1 - q^2)^4, the
  density kernel of LAMMPS' ``sph/rhosum`` (3-d), available as
  ``[model] density_kernel = "quartic"`` for LAMMPS-compatible runs.

All three are normalised, int W dV = 1 (Eq. 6), which the tests check.  Kernels are
selected by an integer id so that the compiled loops branch on a loop invariant.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

WENDLAND_C2 = 0
LUCY = 1
QUARTIC = 2
KERNEL_IDS = {"wendland_c2": WENDLAND_C2, "lucy": LUCY, "quartic": QUARTIC}

_WENDLAND_NORM = 21.0 / (2.0 * math.pi)
_LUCY_NORM = 105.0 / (16.0 * math.pi)
_QUARTIC_NORM = 3465.0 / (512.0 * math.pi)


def kernel_id(name: str) -> int:
    """Integer id of the kernel called ``name`` (``wendland_c2``, ``lucy``, ``quartic``)."""
    try:
        return KERNEL_IDS[name]
    except KeyError:
        raise ValueError(f"unknown kernel {name!r}; allowed: {', '.join(KERNEL_IDS)}") from None


@njit(cache=True, inline="always")
def kernel_value(r, support_radius, kind):
    """W(r, h) of Eq. 8 (``kind`` = WENDLAND_C2), Lucy (LUCY) or quartic (QUARTIC),
    in 1/m^3."""
    q = r / support_radius
    if q >= 1.0:
        return 0.0
    h3 = support_radius * support_radius * support_radius
    omq = 1.0 - q
    if kind == WENDLAND_C2:
        omq2 = omq * omq
        return _WENDLAND_NORM / h3 * omq2 * omq2 * (1.0 + 4.0 * q)
    if kind == QUARTIC:
        b = 1.0 - q * q
        b2 = b * b
        return _QUARTIC_NORM / h3 * b2 * b2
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
    if kind == QUARTIC:
        # d/dq (1-q^2)^4 = -8 q (1-q^2)^3
        b = 1.0 - q * q
        return -8.0 * _QUARTIC_NORM / h4 * q * b * b * b
    # d/dq [(1+3q)(1-q)^3] = -12 q (1-q)^2
    return -12.0 * _LUCY_NORM / h4 * q * omq * omq


# ---- forms for the hot loops: constants hoisted, no division per pair -------------
@njit(cache=True)
def value_factor(support_radius, kind):
    """Constant C with W(r) = C * kernel_shape(q)."""
    if kind == WENDLAND_C2:
        norm = _WENDLAND_NORM
    elif kind == QUARTIC:
        norm = _QUARTIC_NORM
    else:
        norm = _LUCY_NORM
    return norm / support_radius**3


@njit(cache=True)
def gradient_factor(support_radius, kind):
    """Constant G with (dW/dr) / r = G * kernel_gradient_shape(q)."""
    if kind == WENDLAND_C2:
        return -20.0 * _WENDLAND_NORM / support_radius**5
    if kind == QUARTIC:
        return -8.0 * _QUARTIC_NORM / support_radius**5
    return -12.0 * _LUCY_NORM / support_radius**5


@njit(cache=True, inline="always")
def kernel_shape(q, kind):
    """W / C for q = r/h <= 1: (1-q)^4 (1+4q) (Wendland C2), (1-q^2)^4 (quartic) or
    (1+3q)(1-q)^3 (Lucy); all vanish at q = 1."""
    omq = 1.0 - q
    if kind == WENDLAND_C2:
        omq2 = omq * omq
        return omq2 * omq2 * (1.0 + 4.0 * q)
    if kind == QUARTIC:
        b = 1.0 - q * q
        b2 = b * b
        return b2 * b2
    return (1.0 + 3.0 * q) * omq * omq * omq


@njit(cache=True, inline="always")
def kernel_shape_r2(r2, inv_h, inv_h2, kind):
    """kernel_shape at r = sqrt(r2), clamped to q <= 1 (0 beyond the support): the
    quartic kernel is a polynomial in q^2 and takes no square root."""
    if kind == QUARTIC:
        b = 1.0 - min(r2 * inv_h2, 1.0)
        b2 = b * b
        return b2 * b2
    return kernel_shape(min(np.sqrt(r2) * inv_h, 1.0), kind)


@njit(cache=True, inline="always")
def kernel_gradient_shape(q, kind):
    """((dW/dr)/r) / G for q < 1: (1-q)^3 (Wendland C2), (1-q^2)^3 (quartic) or
    (1-q)^2 (Lucy)."""
    omq = 1.0 - q
    if kind == WENDLAND_C2:
        return omq * omq * omq
    if kind == QUARTIC:
        b = 1.0 - q * q
        return b * b * b
    return omq * omq
