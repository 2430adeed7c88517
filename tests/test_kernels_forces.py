"""Smoothing kernels (Eq. 8 corrected, Lucy) and the pairwise force (Eq. 11-12).

Expected values are derived here from the formulas of SPEC.md §1 (not copied from
running the code): normalisation by Gauss-Legendre quadrature (exact for these
piecewise polynomials), derivatives by central differences, the zero of the pair
force as the root of the cubic worked out below.
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pfsph import forces, kernels, physics

H = 1.71e-4                       # the paper's support radius (m)
KERNELS = [kernels.WENDLAND_C2, kernels.LUCY, kernels.QUARTIC]
KERNEL_NAMES = {kernels.WENDLAND_C2: "wendland_c2", kernels.LUCY: "lucy",
                kernels.QUARTIC: "quartic"}


def W(r, kind, h=H):
    return kernels.kernel_value(float(r), h, kind)


def dW(r, kind, h=H):
    return kernels.kernel_derivative(float(r), h, kind)


# ----------------------------------------------------------------------------- kernels
def test_kernel_ids():
    assert kernels.kernel_id("wendland_c2") == kernels.WENDLAND_C2
    assert kernels.kernel_id("lucy") == kernels.LUCY
    assert kernels.kernel_id("quartic") == kernels.QUARTIC
    with pytest.raises(ValueError):
        kernels.kernel_id("cubic_spline")


@pytest.mark.parametrize("kind", KERNELS, ids=KERNEL_NAMES.get)
@pytest.mark.parametrize("h", [1.71e-4, 3.42e-4, 1.0])
def test_kernel_normalised(kind, h):
    # int W dV = int_0^h 4 pi r^2 W(r) dr; the integrand is a polynomial of degree
    # <= 7 on [0, h], so 20-point Gauss-Legendre is exact to rounding.
    x, w = np.polynomial.legendre.leggauss(20)
    r = 0.5 * h * (x + 1.0)
    integrand = np.array([4.0 * math.pi * ri**2 * W(ri, kind, h) for ri in r])
    total = 0.5 * h * np.dot(w, integrand)
    assert total == pytest.approx(1.0, rel=1e-12, abs=0)


@pytest.mark.parametrize("kind", KERNELS, ids=KERNEL_NAMES.get)
def test_kernel_closed_form(kind):
    # the printed formulas of kernels.py / SPEC §1 at a few radii
    for q in (0.0, 0.2, 0.5, 0.9):
        if kind == kernels.WENDLAND_C2:
            expect = 21.0 / (2.0 * math.pi * H**3) * (1 - q) ** 4 * (1 + 4 * q)
        elif kind == kernels.QUARTIC:
            # LAMMPS sph/rhosum (3-d): 2.1541870227086614782 / h^3 (1 - r^2/h^2)^4
            expect = 2.1541870227086614782 / H**3 * (1 - q * q) ** 4
        else:
            expect = 105.0 / (16.0 * math.pi * H**3) * (1 + 3 * q) * (1 - q) ** 3
        assert W(q * H, kind) == pytest.approx(expect, rel=1e-13)


@pytest.mark.parametrize("kind", KERNELS, ids=KERNEL_NAMES.get)
def test_kernel_derivative_matches_finite_differences(kind):
    eps = 1e-6 * H
    scale = max(abs(dW(q * H, kind)) for q in np.linspace(0, 1, 101))
    for q in np.linspace(0.01, 0.99, 57):
        r = q * H
        fd = (W(r + eps, kind) - W(r - eps, kind)) / (2 * eps)
        assert dW(r, kind) == pytest.approx(fd, rel=1e-6, abs=1e-8 * scale)
        assert dW(r, kind) < 0.0          # monotonically decreasing inside the support
    assert dW(0.0, kind) == 0.0           # smooth at the origin


@pytest.mark.parametrize("kind", KERNELS, ids=KERNEL_NAMES.get)
def test_kernel_compact_support_and_continuity_at_h(kind):
    w0 = W(0.0, kind)
    g_max = max(abs(dW(q * H, kind)) for q in np.linspace(0, 1, 1001))
    assert W(H, kind) == 0.0 and dW(H, kind) == 0.0
    assert W(1.5 * H, kind) == 0.0 and dW(1.5 * H, kind) == 0.0
    # approaching h from inside both W and dW/dr go to 0 (Wendland ~ (1-q)^4 / (1-q)^3,
    # Lucy ~ (1-q)^3 / (1-q)^2): continuous W and continuous derivative at h
    for eps in (1e-2, 1e-3, 1e-4):
        assert 0.0 < W(H * (1 - eps), kind) < 20 * eps**3 * w0
        assert 0.0 < -dW(H * (1 - eps), kind) < 20 * eps**2 * g_max


@pytest.mark.parametrize("kind", KERNELS, ids=KERNEL_NAMES.get)
def test_hot_loop_kernel_forms(kind):
    c = kernels.value_factor(H, kind)
    g = kernels.gradient_factor(H, kind)
    for q in np.linspace(0.0, 0.999, 200):
        r = q * H
        assert c * kernels.kernel_shape(q, kind) == pytest.approx(W(r, kind), rel=1e-13, abs=0)
        assert g * kernels.kernel_gradient_shape(q, kind) * r == pytest.approx(
            dW(r, kind), rel=1e-13, abs=1e-300)


@pytest.mark.parametrize("kind", KERNELS, ids=KERNEL_NAMES.get)
def test_squared_distance_kernel_form(kind):
    """The density pass evaluates W from r^2 (no square root for the quartic kernel);
    it must equal W inside the support and be exactly 0 on and beyond it."""
    c = kernels.value_factor(H, kind)
    for r in np.concatenate((np.linspace(0.0, 0.999 * H, 150), [H, 1.5 * H, 10 * H])):
        shape = kernels.kernel_shape_r2(r * r, 1.0 / H, 1.0 / H**2, kind)
        if r >= H:
            assert shape == 0.0
        else:
            assert c * shape == pytest.approx(W(r, kind), rel=1e-12, abs=1e-300)


# ----------------------------------------------------------------------------- spline psi
def psi(r, support):
    return forces.spline_shape(float(r), support)


def test_spline_end_values():
    for support in (H, 0.5 * H):
        assert psi(0.0, support) == 1.0
        assert psi(support, support) == 0.0
        assert psi(2.0 * support, support) == 0.0
        assert 0.0 < psi(support * (1 - 1e-3), support) < 1e-8


def test_spline_continuous_and_c1_at_half():
    Hs = H
    half = 0.5 * Hs
    eps = 1e-7 * Hs
    assert psi(half, Hs) == pytest.approx(0.25, rel=1e-14)
    assert psi(half - eps, Hs) == pytest.approx(0.25, abs=1e-6)
    # one-sided slopes agree: d psi/dq = -12 q + 18 q^2 = -1.5 and -6 (1-q)^2 = -1.5
    left = (psi(half, Hs) - psi(half - eps, Hs)) / eps * Hs
    right = (psi(half + eps, Hs) - psi(half, Hs)) / eps * Hs
    assert left == pytest.approx(-1.5, rel=1e-5)
    assert right == pytest.approx(-1.5, rel=1e-5)


def test_spline_array_and_scalar_agree():
    r = np.linspace(0.0, 1.2 * H, 301)
    for support in (H, 0.5 * H):
        scalar = np.array([psi(x, support) for x in r])
        np.testing.assert_allclose(forces.spline_shape_array(r, support), scalar, rtol=1e-14,
                                   atol=1e-16)
        assert np.all(np.diff(scalar) <= 1e-15)      # non-increasing in r


# ----------------------------------------------------------------------------- F(r), Eq. 11
S, A = 3.5e-6, 8.0


def F(r, strength=S, ratio=A):
    return float(forces.pair_force_curve(np.array([r]), H, strength, ratio)[0])


def test_pair_force_break_points():
    # q = r/h.  psi(r; h/2) breaks at q = 1/4 and vanishes from q = 1/2; psi(r; h)
    # breaks at q = 1/2 and vanishes at q = 1.
    psi_h_quarter = 1 - 6 / 16 + 6 / 64          # psi(h/4; h) = 0.71875
    assert F(0.0) == pytest.approx(S * (A - 1), rel=1e-14)
    assert F(0.25 * H) == pytest.approx(S * (A * 0.25 - psi_h_quarter), rel=1e-13)
    assert F(0.5 * H) == pytest.approx(-0.25 * S, rel=1e-13)
    assert F(H) == 0.0
    assert F(1.3 * H) == 0.0
    # continuity across every break point
    for rb in (0.25 * H, 0.5 * H, H):
        assert F(rb * (1 - 1e-9)) == pytest.approx(F(rb * (1 + 1e-9)), abs=1e-7 * S)


def _analytic_root(ratio):
    """Zero of F on h/4 <= r < h/2, q = r/h:
    A 2 (1 - 2q)^3 - (1 - 6 q^2 + 6 q^3) = 0, i.e.
    -(16 A + 6) q^3 + (24 A + 6) q^2 - 12 A q + (2 A - 1) = 0."""
    roots = np.roots([-(16 * ratio + 6), 24 * ratio + 6, -12 * ratio, 2 * ratio - 1])
    real = [z.real for z in roots if abs(z.imag) < 1e-12 and 0.25 <= z.real < 0.5]
    assert len(real) == 1
    return real[0]


def test_pair_force_single_zero_crossing():
    q0 = _analytic_root(A)
    assert q0 == pytest.approx(0.3377, abs=1e-4)          # SPEC: "repulsive below ~0.34 h"
    r0 = brentq(F, 0.25 * H, 0.5 * H, xtol=1e-14 * H)
    assert abs(r0 / H - q0) < 1e-6
    # repulsive below, attractive above, nothing beyond h: exactly one sign change
    r = np.linspace(0.0, 1.2 * H, 4801)
    f = forces.pair_force_curve(r, H, S, A)
    assert np.all(f[r < r0 * (1 - 1e-6)] > 0)
    assert np.all(f[(r > r0 * (1 + 1e-6)) & (r < H)] < 0)
    assert np.all(f[r >= H] == 0)
    sign = np.sign(f[r < H])
    assert np.count_nonzero(np.diff(sign) != 0) == 1


def test_pair_force_scalar_and_vectorised_agree():
    for r in np.linspace(0.0, 1.1 * H, 111):
        assert forces.pair_force_magnitude(r, H, S, A) == pytest.approx(F(r), rel=1e-14, abs=1e-22)


@pytest.mark.parametrize("strength,ratio", [(3.5e-6, 8.0), (1.3e-6, 24.0), (2.0, 3.0)])
def test_hot_loop_pair_force_matches_curve(strength, ratio):
    r = np.linspace(1e-3 * H, 0.9999 * H, 2000)
    expect = forces.pair_force_curve(r, H, strength, ratio)
    got = np.array([physics._pair_force_over_r(x / H, 1.0 / x, strength, ratio) * x for x in r])
    np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-14 * strength)


@pytest.mark.parametrize("n_points", [2, 50, 2000])
def test_table_lookup_is_linear_interpolation_in_r2(n_points):
    """LAMMPS' linear table (pair_style table linear N): F/r at a node is the node
    value, between nodes the straight line in r^2, below the inner radius the first
    bin continued.  The force loop's lookup without the upper clamp
    (``within``, for r^2 < h^2) gives the same numbers, also at
    the largest double below h^2."""
    t = forces.PairTable(H, S, A, n_points, H / n_points)
    rows = t.rows
    lookup = lambda r2: forces.table_force_over_r(r2, rows, t.inner_sq, t.inv_delta)
    within = lambda r2: forces.table_force_over_r(r2, rows, t.inner_sq, t.inv_delta, True)
    scale = np.abs(t.force_over_r).max()
    for k in range(n_points - 1):
        assert lookup(t.rsq[k]) == pytest.approx(t.force_over_r[k], rel=1e-12, abs=1e-12 * scale)
    rng = np.random.default_rng(3)
    r2 = np.concatenate([rng.uniform(0.0, H * H, 2000), t.rsq[:-1],
                         [0.0, 0.5 * t.inner_sq, np.nextafter(H * H, 0.0)]])
    expect = np.interp(r2, t.rsq, t.force_over_r)
    below = r2 < t.inner_sq          # the first bin's line continued
    expect[below] = t.force_over_r[0] + (r2[below] - t.rsq[0]) * t.inv_delta * t.delta_force_over_r[0]
    got = np.array([lookup(x) for x in r2])
    np.testing.assert_allclose(got, expect, rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_array_equal(np.array([within(x) for x in r2]), got)
    with pytest.raises(ValueError, match="too narrow"):     # bins of rounding width
        forces.PairTable(H, S, A, n_points, H * (1 - 1e-14))


@pytest.mark.parametrize("gamma", [3.0, 7.0, 5.5])
def test_tait_pressure_eq14(gamma):
    """Eq. 14-15 (integer exponents are evaluated by multiplication): P(rho0) = 0,
    P = c^2 rho0 / gamma [(rho/rho0)^gamma - 1] and dP/drho = c^2 at rho0."""
    rho0, c = 1000.0, 4.5
    assert physics.pressure_from_density(rho0, rho0, c, gamma) == 0.0
    for rho in (700.0, 990.0, 1013.0, 1500.0):
        expected = c * c * rho0 / gamma * (math.pow(rho / rho0, gamma) - 1.0)
        assert physics.pressure_from_density(rho, rho0, c, gamma) == pytest.approx(expected, rel=1e-13)
    eps = 1e-4 * rho0
    slope = (physics.pressure_from_density(rho0 + eps, rho0, c, gamma)
             - physics.pressure_from_density(rho0 - eps, rho0, c, gamma)) / (2 * eps)
    assert slope == pytest.approx(c * c, rel=1e-6)
