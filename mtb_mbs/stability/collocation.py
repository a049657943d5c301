"""Orthogonal collocation of periodic orbits (the discretization of AUTO-07p
and MatCont; Doedel, Keller & Kernévez 1991, Ascher & Russell 1981 §5).

A T-periodic orbit of ẋ = f(x, p) is written on the unit interval,
u(τ) = x(Tτ), τ ∈ [0, 1]:

    u'(τ) = T f(u(τ), p),   u(1) = u(0),

plus a phase condition and (in continuation) a pseudo-arclength condition.
Mesh 0 = τ_0 < … < τ_N = 1 (``ntst`` = N intervals, widths h_j); on each
interval u is a polynomial of degree m (``ncol`` = m) given by its values at
m + 1 equally spaced nodes τ_j + i h_j/m, i = 0…m (continuous across mesh
points).  The ODE is imposed at the m Gauss–Legendre points z_jk = τ_j + c_k h_j
of every interval:

    Σ_i ℓ_i'(c_k) u_{j,i} − h_j T f(Σ_i ℓ_i(c_k) u_{j,i}, p) = 0,

ℓ_i the Lagrange basis of the nodes on [0, 1].  Error: O(h^{m+1}) uniformly,
O(h^{2m}) at the mesh points and in T (superconvergence of Gauss points).
Integral conditions use the Gauss quadrature of the interpolants,
⟨a, b⟩ = Σ_j h_j Σ_k w_k a(z_jk)·b(z_jk):

    phase (AUTO):        ∫ u(τ)·u_ref'(τ) dτ = 0,
    pseudo-arclength:    ⟨u − u_0, u̇_0⟩ + θ_T (T − T_0) Ṫ_0 + θ_p (p − p_0) ṗ_0 = Δs.

Linear algebra (:func:`solve_bordered`, compiled): the Newton matrix is
block-sparse.  Stage 1 eliminates the m − 1 interior nodes of every interval
by Gaussian elimination with partial pivoting ("condensation of parameters",
AUTO), leaving n equations per interval in the mesh-point values,
Ã_j U_j + B̃_j U_{j+1} + P̃_j (δT, δp) = r̃_j; stage 2 eliminates U_1 … U_{N−1}
one after another with partial pivoting over the stacked pair of block rows
(the stable structured elimination of AUTO's reduction), carrying the two
bordering rows along; the last (2n + 2) system in (U_0, U_N, δT, δp) is solved
densely.  The remaining block relation E U_0 + F U_N = 0 of the linearized
collocation equations is the discrete monodromy: the Floquet multipliers are
the eigenvalues of the pencil (−E, F), i.e. of M = −F⁻¹E (AUTO's method,
Fairgrieve & Jepson 1991 use the same reduced pencil).  The determinant of
the bordered matrix (product of pivots) is the test function of branch points.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from electromagnetics._jit import njit


# ---------------------------------------------------------------------------
# Gauss points and the Lagrange basis of the equally spaced nodes
# ---------------------------------------------------------------------------
@lru_cache(maxsize=None)
def gauss_legendre(m: int):
    """Gauss–Legendre points c_k and weights w_k on [0, 1] (Σ w_k = 1)."""
    x, w = np.polynomial.legendre.leggauss(int(m))
    return 0.5 * (x + 1.0), 0.5 * w


def lagrange_basis(m: int, s):
    """ℓ_i(s) and ℓ_i'(s) (shape (len(s), m + 1)) of the nodes σ_i = i/m."""
    s = np.ascontiguousarray(np.atleast_1d(np.asarray(s, float)))
    return _lagrange_kernel(int(m), s)


@njit
def _lagrange_kernel(m, s):
    K = s.size
    V = np.empty((K, m + 1))
    dV = np.empty((K, m + 1))
    for i in range(m + 1):
        den = 1.0
        for q in range(m + 1):
            if q != i:
                den *= (i - q) / m
        for k in range(K):
            prod = 1.0
            dsum = 0.0
            for q in range(m + 1):
                if q == i:
                    continue
                # d/ds Π (s − σ_q): product rule, accumulated with the running product
                dsum = dsum * (s[k] - q / m) + prod
                prod *= (s[k] - q / m)
            V[k, i] = prod / den
            dV[k, i] = dsum / den
    return V, dV


@dataclass(frozen=True)
class Scheme:
    """Collocation scheme of degree m: Gauss points c (m,), weights w (m,),
    L[k, i] = ℓ_i(c_k), D[k, i] = ℓ_i'(c_k) (m, m + 1)."""
    m: int
    c: np.ndarray
    w: np.ndarray
    L: np.ndarray
    D: np.ndarray


@lru_cache(maxsize=None)
def scheme(m: int) -> Scheme:
    if int(m) < 1:
        raise ValueError(f"ncol = {m}: the collocation degree must be >= 1")
    c, w = gauss_legendre(int(m))
    L, D = lagrange_basis(int(m), c)
    return Scheme(m=int(m), c=c, w=w, L=np.ascontiguousarray(L), D=np.ascontiguousarray(D))


def node_index(N: int, m: int) -> np.ndarray:
    """(N, m + 1) indices of the nodes of every interval in the node array (N m + 1 rows)."""
    return np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]


def node_times(tau: np.ndarray, m: int) -> np.ndarray:
    """All N m + 1 node times of the mesh ``tau`` (N + 1,)."""
    h = np.diff(tau)
    t = (tau[:-1, None] + h[:, None] * (np.arange(m) / m)[None, :]).ravel()
    return np.concatenate([t, [tau[-1]]])


def evaluate_piecewise(tau: np.ndarray, U: np.ndarray, m: int, t) -> np.ndarray:
    """u(t) of the piecewise polynomial (mesh ``tau``, nodes U (N m + 1, n)) at
    times t ∈ [0, 1] (periodic wrap), (len(t), n)."""
    t = np.mod(np.atleast_1d(np.asarray(t, float)), 1.0)
    N = tau.size - 1
    j = np.clip(np.searchsorted(tau, t, side="right") - 1, 0, N - 1)
    s = (t - tau[j]) / (tau[j + 1] - tau[j])
    V, _ = lagrange_basis(m, s)                            # (len(t), m+1)
    blocks = U[node_index(N, m)[j]]                        # (len(t), m+1, n)
    return np.einsum("ti,tin->tn", V, blocks)


# ---------------------------------------------------------------------------
# compiled kernels
# ---------------------------------------------------------------------------
@njit
def collocation_residual(U, h, T, F, D):
    """Collocation residuals Σ_i D[k,i] u_{j,i} − h_j T F_jk, (N m, n)."""
    N = h.size
    m = D.shape[0]
    n = U.shape[1]
    R = np.empty((N * m, n))
    for j in range(N):
        for k in range(m):
            c = j * m + k
            for r in range(n):
                acc = -h[j] * T * F[c, r]
                for i in range(m + 1):
                    acc += D[k, i] * U[j * m + i, r]
                R[c, r] = acc
    return R


@njit
def _eliminate(W, first, ncols_elim, col0, nrows, B, sign_logdet):
    """Gaussian elimination with partial pivoting of columns col0 … col0+ncols_elim−1
    of W[first:first+nrows]; the bordering rows B are reduced with the same pivots.
    Returns False if a pivot is exactly zero.  sign_logdet = [sign, log|det|]."""
    wc = W.shape[1]
    for cc in range(ncols_elim):
        col = col0 + cc
        r0 = first + cc
        best = abs(W[r0, col])
        pr = r0
        for r in range(r0 + 1, first + nrows):
            a = abs(W[r, col])
            if a > best:
                best = a
                pr = r
        if best == 0.0 or not np.isfinite(best):
            return False
        if pr != r0:
            for q in range(wc):
                tmp = W[r0, q]
                W[r0, q] = W[pr, q]
                W[pr, q] = tmp
            sign_logdet[0] = -sign_logdet[0]
        piv = W[r0, col]
        if piv < 0.0:
            sign_logdet[0] = -sign_logdet[0]
        sign_logdet[1] += np.log(abs(piv))
        # the pivot row is zero in the columns col0 … col−1 eliminated before
        for r in range(r0 + 1, first + nrows):
            f = W[r, col] / piv
            if f != 0.0:
                for q in range(col0):
                    W[r, q] -= f * W[r0, q]
                for q in range(col, wc):
                    W[r, q] -= f * W[r0, q]
        for b in range(B.shape[0]):
            f = B[b, col] / piv
            if f != 0.0:
                for q in range(col0):
                    B[b, q] -= f * W[r0, q]
                for q in range(col, wc):
                    B[b, q] -= f * W[r0, q]
    return True


@njit
def solve_bordered(h, T, F, A, Fp, L, D, bord_c, bord_w, rhs):
    """Solve the bordered collocation Newton system J y = rhs (k right-hand sides).

    Unknowns y: node values (N m + 1, n) flattened, then δT, δp.  Rows: the
    collocation equations (j, k) (n each), periodicity u_{Nm} − u_0 (n), two
    bordering rows b = 0, 1 whose coefficient on node (j, i) is
    Σ_k ℓ_i(c_k) bord_c[b, jm + k] and on (T, p) bord_w[b].
    F, A, Fp: f, ∂f/∂x, ∂f/∂p at the Gauss points (N m, n[, n]).
    Returns (ok, y (size, k), E, Fm, sign, log|det|); E U_0 + Fm U_N = 0 is the
    reduced homogeneous relation (monodromy M = −Fm⁻¹ E).
    """
    N = h.size
    m = L.shape[0]
    n = F.shape[1]
    k = rhs.shape[1]
    mn = m * n
    ni = (m - 1) * n
    nl = (m + 1) * n
    wc = nl + 2 + k
    nu = (N * m + 1) * n
    ok = True
    sl = np.array([1.0, 0.0])
    piv1 = np.zeros((N, ni, wc))
    cond = np.zeros((N, n, wc))
    Bn = np.zeros((2, N + 1, n))
    Bw = np.zeros((2, 2))
    Brhs = np.zeros((2, k))
    for b in range(2):
        Bw[b, 0] = bord_w[b, 0]
        Bw[b, 1] = bord_w[b, 1]
        for q in range(k):
            Brhs[b, q] = rhs[N * mn + n + b, q]
    W = np.empty((mn, wc))
    Bl = np.empty((2, wc))
    # ---- stage 1: condensation of the interior nodes of every interval
    for j in range(N):
        hj = h[j]
        for row in range(mn):
            for q in range(wc):
                W[row, q] = 0.0
        for kk in range(m):
            c = j * m + kk
            for i in range(m + 1):
                a = D[kk, i]
                bb = hj * T * L[kk, i]
                for r in range(n):
                    row = kk * n + r
                    for s in range(n):
                        W[row, i * n + s] = -bb * A[c, r, s]
                    W[row, i * n + r] += a
            for r in range(n):
                row = kk * n + r
                W[row, nl] = -hj * F[c, r]
                W[row, nl + 1] = -hj * T * Fp[c, r]
                for q in range(k):
                    W[row, nl + 2 + q] = rhs[c * n + r, q]
        for b in range(2):
            for q in range(wc):
                Bl[b, q] = 0.0
            for i in range(m + 1):
                for kk in range(m):
                    lk = L[kk, i]
                    c = j * m + kk
                    for s in range(n):
                        Bl[b, i * n + s] += lk * bord_c[b, c, s]
        if not _eliminate(W, 0, ni, n, mn, Bl, sl):
            ok = False
            break
        piv1[j] = W[:ni]
        cond[j] = W[ni:]
        for b in range(2):
            for s in range(n):
                Bn[b, j, s] += Bl[b, s]
                Bn[b, j + 1, s] += Bl[b, mn + s]
            Bw[b, 0] += Bl[b, nl]
            Bw[b, 1] += Bl[b, nl + 1]
            for q in range(k):
                Brhs[b, q] += Bl[b, nl + 2 + q]
    y = np.zeros((nu + 2, k))
    E = np.zeros((n, n))
    Fm = np.zeros((n, n))
    if not ok:
        return False, y, E, Fm, 0.0, -np.inf
    # ---- stage 2: eliminate U_1 … U_{N-1}; S columns [U_0 | U_j | U_j+1 | T p | rhs]
    sc = 3 * n + 2 + k
    piv2 = np.zeros((N, n, sc))
    run = np.zeros((n, 2 * n + 2 + k))
    for r in range(n):
        for s in range(n):
            run[r, s] = cond[0, r, s]
            run[r, n + s] = cond[0, r, mn + s]
        for q in range(2 + k):
            run[r, 2 * n + q] = cond[0, r, nl + q]
    S = np.empty((2 * n, sc))
    Bs = np.empty((2, sc))
    for j in range(1, N):
        for r in range(2 * n):
            for q in range(sc):
                S[r, q] = 0.0
        for r in range(n):
            for s in range(n):
                S[r, s] = run[r, s]
                S[r, n + s] = run[r, n + s]
                S[n + r, n + s] = cond[j, r, s]
                S[n + r, 2 * n + s] = cond[j, r, mn + s]
            for q in range(2 + k):
                S[r, 3 * n + q] = run[r, 2 * n + q]
                S[n + r, 3 * n + q] = cond[j, r, nl + q]
        for b in range(2):
            for s in range(n):
                Bs[b, s] = Bn[b, 0, s]
                Bs[b, n + s] = Bn[b, j, s]
                Bs[b, 2 * n + s] = Bn[b, j + 1, s]
            Bs[b, 3 * n] = Bw[b, 0]
            Bs[b, 3 * n + 1] = Bw[b, 1]
            for q in range(k):
                Bs[b, 3 * n + 2 + q] = Brhs[b, q]
        if not _eliminate(S, 0, n, n, 2 * n, Bs, sl):
            return False, y, E, Fm, 0.0, -np.inf
        piv2[j] = S[:n]
        for r in range(n):
            for s in range(n):
                run[r, s] = S[n + r, s]
                run[r, n + s] = S[n + r, 2 * n + s]
            for q in range(2 + k):
                run[r, 2 * n + q] = S[n + r, 3 * n + q]
        for b in range(2):
            for s in range(n):
                Bn[b, 0, s] = Bs[b, s]
                Bn[b, j, s] = 0.0
                Bn[b, j + 1, s] = Bs[b, 2 * n + s]
            Bw[b, 0] = Bs[b, 3 * n]
            Bw[b, 1] = Bs[b, 3 * n + 1]
            for q in range(k):
                Brhs[b, q] = Bs[b, 3 * n + 2 + q]
    for r in range(n):
        for s in range(n):
            E[r, s] = run[r, s]
            Fm[r, s] = run[r, n + s]
    # ---- final (2n+2) system in (U_0, U_N, δT, δp)
    nf = 2 * n + 2
    G = np.zeros((nf, nf + k))
    for r in range(n):
        for q in range(2 * n + 2 + k):
            G[r, q] = run[r, q]
        G[n + r, r] = -1.0
        G[n + r, n + r] = 1.0
        for q in range(k):
            G[n + r, nf + q] = rhs[N * mn + r, q]
    for b in range(2):
        for s in range(n):
            G[2 * n + b, s] = Bn[b, 0, s]
            G[2 * n + b, n + s] = Bn[b, N, s]
        G[2 * n + b, 2 * n] = Bw[b, 0]
        G[2 * n + b, 2 * n + 1] = Bw[b, 1]
        for q in range(k):
            G[2 * n + b, nf + q] = Brhs[b, q]
    Bnone = np.zeros((0, nf + k))
    if not _eliminate(G, 0, nf, 0, nf, Bnone, sl):
        return False, y, E, Fm, 0.0, -np.inf
    z = np.zeros((nf, k))
    for q in range(k):
        for r in range(nf - 1, -1, -1):
            acc = G[r, nf + q]
            for s in range(r + 1, nf):
                acc -= G[r, s] * z[s, q]
            z[r, q] = acc / G[r, r]
    # ---- back substitution
    Ub = np.zeros((N + 1, n, k))
    for q in range(k):
        for s in range(n):
            Ub[0, s, q] = z[s, q]
            Ub[N, s, q] = z[n + s, q]
        for j in range(N - 1, 0, -1):
            P = piv2[j]
            rv = np.empty(n)
            for r in range(n):
                acc = P[r, 3 * n + 2 + q] - P[r, 3 * n] * z[2 * n, q] - P[r, 3 * n + 1] * z[2 * n + 1, q]
                for s in range(n):
                    acc -= P[r, s] * Ub[0, s, q] + P[r, 2 * n + s] * Ub[j + 1, s, q]
                rv[r] = acc
            for r in range(n - 1, -1, -1):
                acc = rv[r]
                for s in range(r + 1, n):
                    acc -= P[r, n + s] * Ub[j, s, q]
                Ub[j, r, q] = acc / P[r, n + r]
        for j in range(N):
            P = piv1[j]
            xi = np.empty(ni)
            rv = np.empty(ni)
            for r in range(ni):
                acc = P[r, nl + 2 + q] - P[r, nl] * z[2 * n, q] - P[r, nl + 1] * z[2 * n + 1, q]
                for s in range(n):
                    acc -= P[r, s] * Ub[j, s, q] + P[r, mn + s] * Ub[j + 1, s, q]
                rv[r] = acc
            for r in range(ni - 1, -1, -1):
                acc = rv[r]
                for s in range(r + 1, ni):
                    acc -= P[r, n + s] * xi[s]
                xi[r] = acc / P[r, n + r]
            for s in range(n):
                y[(j * m) * n + s, q] = Ub[j, s, q]
            for i in range(1, m):
                for s in range(n):
                    y[(j * m + i) * n + s, q] = xi[(i - 1) * n + s]
        for s in range(n):
            y[(N * m) * n + s, q] = Ub[N, s, q]
        y[nu, q] = z[2 * n, q]
        y[nu + 1, q] = z[2 * n + 1, q]
    return True, y, E, Fm, sl[0], sl[1]
