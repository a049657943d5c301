"""RODAS4: compiled Rosenbrock integrator with the exact Jacobian (numba).

Stiffly accurate, L-stable Rosenbrock method of order 4 with an embedded solution
of order 3, six stages (Hairer & Wanner, Solving Ordinary Differential Equations II,
2nd ed., Springer 1996, §VI.4, method RODAS). In the transformed form, with
W = I/(hγ) − J, J = ∂f/∂x(t₀, x₀), f_t = ∂f/∂t(t₀, x₀):

    W kᵢ = f(t₀ + αᵢ h, x₀ + Σ_{j<i} a_ij k_j) + Σ_{j<i} (c_ij/h) k_j + h γᵢ f_t
    x₁ = x₀ + Σ mᵢ kᵢ,    error estimate e = k₆  (x₁ minus the embedded solution)

One LU of W per step (partial pivoting, in place; for a second-order system
q̇ = v the kinematic rows are eliminated first, so that only the (v, z) block is
factored), the Jacobian evaluated at every accepted point. Step control on err = RMS(e / (atol + rtol·max(|x₀|, |x₁|))):
h_new = h·min(6, max(0.2, 0.9·err^(−1/4))), no growth right after a rejection.
The stiff linear frame modes and the stiff regularized friction at standstill
need no small steps: the step is set by the accuracy of the slow dynamics only.

``integrate(args, ...)`` integrates the compiled full model
(``full_rhs.full_fun`` / ``full_rhs.full_jac`` on a drive segment, ``args`` from
``FullModel.kernel_args``) and records every accepted step (t, x, ẋ) for Hermite
output. The two functions are module globals, not arguments, so that numba can
cache the compiled integrator on disk (a function taking functions as arguments
is recompiled in every process).
"""
from __future__ import annotations

import math

import numpy as np

from electromagnetics._jit import njit
from mtb_mbs.mbs.full_rhs import full_fun, full_jac

# RODAS4 coefficients (Hairer & Wanner 1996, transformed form; A, C strictly lower triangular)
GAMMA = 0.25
ALPHA = np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0])
GAMMA_I = np.array([0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0])
_A = (1.544, 0.9466785280815826, 0.2557011698983284, 3.314825187068521, 2.896124015972201,
      0.9986419139977817, 1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895,
      1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895, 1.0)
_C = (-5.6688, -2.430093356833875, -0.2063599157091915, -0.1073529058151375, -9.594562251023355,
      -20.47028614809616, 7.496443313967647, -10.24680431464352, -33.99990352819905, 11.7089089320616,
      8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054)


def _lower(vals):
    m = np.zeros((6, 6))
    k = 0
    for i in range(1, 6):
        for j in range(i):
            m[i, j] = vals[k]
            k += 1
    return m


A = _lower(_A)
C = _lower(_C)
M = np.array([_A[6], _A[7], _A[8], _A[9], 1.0, 1.0])
E = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])

# status of integrate()
DONE, FULL, STEP_COLLAPSE, NOT_FINITE, SINGULAR = 0, 1, 2, 3, 4


@njit
def _lu_factor(a, piv):
    """In-place LU with partial pivoting of a (n, n); False if singular."""
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        piv[k] = p
        if big == 0.0 or not math.isfinite(big):
            return False
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            a[i, k] *= inv
            f = a[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]
    return True


@njit
def _lu_solve(lu, piv, b):
    """Solve in place: b ← (LU)⁻¹ P b."""
    n = lu.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= lu[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * b[j]
        b[i] = s / lu[i, i]


@njit
def _w_factor(J, n2, hg, W, piv):
    """LU of the iteration matrix I/(hγ) − J, reduced by the kinematic rows when the first
    n2 equations are q̇ = v (x = (q, v, z), J[:n2] = [0, I, 0]): k_q = hγ (r_q + k_v)
    eliminates k_q, leaving for (k_v, k_z) the (n − n2) matrix
    I/(hγ) − J[n2:, n2:] − hγ [J_vq; J_zq] [I 0]  (W, piv of that size)."""
    n = J.shape[0]
    m = n - n2
    ig = 1.0 / hg
    for i in range(m):
        for j in range(m):
            W[i, j] = -J[n2 + i, n2 + j]
        W[i, i] += ig
        for j in range(n2):   # −hγ J_{·q}: the k_v columns
            W[i, j] -= hg * J[n2 + i, j]
    return _lu_factor(W, piv)


@njit
def _w_solve(J, n2, hg, W, piv, r, out):
    """out = (I/(hγ) − J)⁻¹ r with the factors of :func:`_w_factor`."""
    n = J.shape[0]
    m = n - n2
    b = out[n2:]
    for i in range(m):
        acc = r[n2 + i]
        for j in range(n2):
            acc += hg * J[n2 + i, j] * r[j]
        b[i] = acc
    _lu_solve(W, piv, b)
    for i in range(n2):
        out[i] = hg * (r[i] + out[n2 + i])


@njit
def _integrate(args, t, t_end, x, f, h, rtol, atol, h_max, h_min, T_out, X_out, F_out, coef, n2):
    """Integrate from (t, x) with ẋ = f towards t_end; records accepted steps into
    T_out/X_out/F_out (from index 0) until t_end or the buffers are full.

    coef = (A, C, ALPHA, GAMMA_I, M, E) of the method (module constants); n2 > 0: the first
    n2 equations are q̇ = v with v = x[n2:2 n2] (second-order system, smaller linear solves).
    Returns (n_recorded, t, h_next, status, n_fun, n_jac, n_reject); x and f are
    updated in place to the last accepted state.
    """
    Am, Cm, alpha, gam_i, mw, ew = coef
    n = x.size
    J = np.empty((n, n))
    ft = np.empty(n)
    W = np.empty((n - n2, n - n2))
    piv = np.empty(n - n2, dtype=np.int64)
    R = np.empty(n)
    K = np.empty((6, n))
    Y = np.empty(n)
    F = np.empty(n)
    x1 = np.empty(n)
    f1 = np.empty(n)
    cap = T_out.size
    k_rec = 0
    n_fun = 0
    n_jac = 0
    n_rej = 0
    rejected = False
    need_jac = True
    while k_rec < cap:
        if t >= t_end:
            return k_rec, t, h, DONE, n_fun, n_jac, n_rej
        if need_jac:
            full_jac(t, x, args, J, ft)
            n_jac += 1
            need_jac = False
        h = min(h, h_max)
        last = False
        if t + h >= t_end or t + 1.01 * h >= t_end:
            h = t_end - t
            last = True
        if h < h_min:
            return k_rec, t, h, STEP_COLLAPSE, n_fun, n_jac, n_rej
        hg = h * GAMMA
        if not _w_factor(J, n2, hg, W, piv):
            return k_rec, t, h, SINGULAR, n_fun, n_jac, n_rej
        for s in range(6):
            if s == 0:
                for i in range(n):
                    F[i] = f[i]
            else:
                for i in range(n):
                    acc = x[i]
                    for j in range(s):
                        acc += Am[s, j] * K[j, i]
                    Y[i] = acc
                full_fun(t + alpha[s] * h, Y, args, F)
                n_fun += 1
            for i in range(n):
                acc = F[i] + h * gam_i[s] * ft[i]
                for j in range(s):
                    acc += (Cm[s, j] / h) * K[j, i]
                R[i] = acc
            _w_solve(J, n2, hg, W, piv, R, K[s])
        err = 0.0
        finite = True
        for i in range(n):
            xi = x[i]
            for s in range(6):
                xi += mw[s] * K[s, i]
            x1[i] = xi
            e = 0.0
            for s in range(6):
                e += ew[s] * K[s, i]
            sc = atol + rtol * max(abs(x[i]), abs(xi))
            err += (e / sc) ** 2
            if not math.isfinite(xi):
                finite = False
        err = math.sqrt(err / n)
        if not finite or not math.isfinite(err):
            if h <= 2.0 * h_min:
                return k_rec, t, h, NOT_FINITE, n_fun, n_jac, n_rej
            h *= 0.25
            rejected = True
            n_rej += 1
            continue
        fac = 0.9 * err ** -0.25 if err > 0.0 else 6.0
        fac = max(0.2, min(6.0, fac))
        if err <= 1.0:
            t_new = t_end if last else t + h
            full_fun(t_new, x1, args, f1)
            n_fun += 1
            for i in range(n):
                x[i] = x1[i]
                f[i] = f1[i]
            t = t_new
            T_out[k_rec] = t
            for i in range(n):
                X_out[k_rec, i] = x[i]
                F_out[k_rec, i] = f[i]
            k_rec += 1
            if rejected:
                fac = min(fac, 1.0)
            rejected = False
            need_jac = True
            h = h * fac
        else:
            rejected = True
            n_rej += 1
            h = h * min(fac, 0.9)
    return k_rec, t, h, FULL, n_fun, n_jac, n_rej


COEF = (A, C, ALPHA, GAMMA_I, M, E)


def integrate(args, t, t_end, x, f, h, rtol, atol, h_max, h_min, T_out, X_out, F_out, n2: int = 12):
    """RODAS4 on the compiled full model from (t, x, ẋ = f) towards t_end (see _integrate)."""
    return _integrate(args, float(t), float(t_end), x, f, float(h), float(rtol), float(atol), float(h_max),
                      float(h_min), T_out, X_out, F_out, COEF, int(n2))
