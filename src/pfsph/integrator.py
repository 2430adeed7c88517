"""Modified velocity Verlet (Eq. 16, corrected: the half kick carries the Delta t)
and the time-step limits of Eq. 17.

One step of length dt, with a(t) known:
  1. v(t + dt/2) = v(t) + dt/2 a(t)                           (Eq. 16a)
  2. v_bar(t + dt) = v(t) + dt a(t)    extrapolated velocity   (Eq. 16b)
  3. r(t + dt) = r(t) + dt v(t + dt/2)                         (Eq. 16c)
  4. density, pressure and a(t + dt) at the new positions, with v_bar
  5. v(t + dt) = v(t + dt/2) + dt/2 a(t + dt)                  (Eq. 16d)
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def kick_drift(pos, vel, acc, dt, ref_pos, lower, length, periodic, vel_extrapolated, disp2):
    """Steps 1-3 in place (vel becomes v(t+dt/2)); wraps periodic axes; returns the
    sum of the two largest displacements since ``ref_pos`` (the last neighbour
    build): no pair can have closed in by more than that."""
    n = pos.shape[0]
    for i in prange(n):
        d2 = 0.0
        for a in range(3):
            v_old = vel[i, a]
            vel_extrapolated[i, a] = v_old + dt * acc[i, a]
            v_half = v_old + 0.5 * dt * acc[i, a]
            vel[i, a] = v_half
            x = pos[i, a] + dt * v_half
            d = x - ref_pos[i, a]
            if periodic[a]:
                x -= length[a] * np.floor((x - lower[a]) / length[a])
                d -= length[a] * np.floor(d / length[a] + 0.5)
            pos[i, a] = x
            d2 += d * d
        disp2[i] = d2
    first = second = 0.0
    for i in range(n):
        if disp2[i] > first:
            second = first
            first = disp2[i]
        elif disp2[i] > second:
            second = disp2[i]
    return np.sqrt(first) + np.sqrt(second)


@njit(cache=True, parallel=True)
def final_kick(vel, acc, dt):
    """Step 5 in place: v(t+dt) = v(t+dt/2) + dt/2 a(t+dt)."""
    for i in prange(vel.shape[0]):
        for a in range(3):
            vel[i, a] += 0.5 * dt * acc[i, a]


@njit(cache=True, parallel=True)
def damp(acc, vel, rate):
    """Relaxation damping: a -= rate * v (not part of the paper's model)."""
    for i in prange(acc.shape[0]):
        for a in range(3):
            acc[i, a] -= rate * vel[i, a]


def sound_speed_limit(support_radius, sound_speed):
    """Eq. 17a: dt <= 0.25 h / (3 c)."""
    return 0.25 * support_radius / (3.0 * sound_speed)


def acceleration_limit(support_radius, max_acceleration):
    """Eq. 17b: dt <= 0.25 min_i (h / (3 |a_i|))^(1/2)."""
    if max_acceleration <= 0.0:
        return math.inf
    return 0.25 * math.sqrt(support_radius / (3.0 * max_acceleration))


def viscous_limit(support_radius, viscosity, min_density):
    """Eq. 17c: dt <= min_i rho_i h^2 / (9 mu)."""
    if viscosity <= 0.0:
        return math.inf
    return min_density * support_radius**2 / (9.0 * viscosity)


def time_step_limits(support_radius, sound_speed, viscosity, max_acceleration, min_density):
    """All three limits of Eq. 17 as a dict (s)."""
    return {
        "sound_speed": sound_speed_limit(support_radius, sound_speed),
        "acceleration": acceleration_limit(support_radius, max_acceleration),
        "viscous": viscous_limit(support_radius, viscosity, min_density),
    }


@njit(cache=True, parallel=True)
def _row_norm2(v):
    out = np.empty(v.shape[0])
    for i in prange(v.shape[0]):
        out[i] = v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2]
    return out


def max_norm(v):
    """(max_i |v_i|, argmax) of an (n, 3) array; (0, -1) when empty.  NaN propagates."""
    if v.shape[0] == 0:
        return 0.0, -1
    n2 = _row_norm2(v)
    if not np.all(np.isfinite(n2)):
        bad = int(np.flatnonzero(~np.isfinite(n2))[0])
        return math.nan, bad
    k = int(np.argmax(n2))
    return math.sqrt(n2[k]), k
