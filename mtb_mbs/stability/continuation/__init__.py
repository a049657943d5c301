"""Numerical continuation of equilibria and periodic orbits in one parameter
(thesis §3.5.1 Eq. 9-12, MODEL §7), BifurcationKit-style: a *problem*
(:class:`ContinuationProblem`: the system ẋ = F(x, p) and which parameter p
is freed), *options* (:class:`ContinuationOptions`: steps, bounds,
tolerances) and the *algorithm* (:func:`continue_equilibria`,
:func:`continue_cycles`) are kept apart; results are
:class:`mtb_mbs.stability.branch.Branch` objects.

Equilibria: pseudo-arclength continuation of F(x, p) = 0 in scaled
variables z = (x/x_s, p/p_s): tangent predictor z + Δs τ, Newton corrector
on [F; τ·(z − z_pred)] = 0 (the augmented Jacobian also gives the next
tangent, oriented by the previous one), which also passes folds.
``ContinuationOptions.corrector`` = "moore-penrose" (MatCont's corrector,
thesis §3.5.1 footnote: Newton steps orthogonal to the tangent updated at
every iterate) or "natural" (p fixed at the predicted value: natural-parameter
continuation, stops at a fold); ``predictor`` = "tangent" or "secant".  Test functions (sign changes, refined by the secant method on the step
length): H: Re of the critical complex pair; LP: dp/ds; BP: det of the
augmented Jacobian.  Eigenvalues are tracked from point to point by nearest
neighbour.

Periodic orbits (shooting): unknowns (x0, T, p) with x0 on the Poincaré
hyperplane through the previous orbit's point, normal to the flow there,
    φ(T; x0, p) − x0 = 0,   (x0 − x_ref)·f(x_ref) = 0,   τ·(z − z_pred) = 0
(pseudo-arclength condition; thesis §3.5.1 and its footnote).  φ, the
monodromy matrix M(T) = ∂φ/∂x0 (Eq. 10, Ṁ = A(t) M, M(0) = I) and ∂φ/∂p come
from one integration of the variational equations; the Floquet multipliers are
the eigenvalues of M, the trivial one (eigenvector along f(x0)) is reported
separately.  The corrector is a chord Newton with the last Jacobian, refreshed
when it stalls.  Test functions: LPC: dp/ds (a real multiplier at +1); PD:
Π(μ_i + 1); NS: Π_{i<j}(μ_i μ_j − 1) with a complex pair on the unit circle;
BPC: det of the augmented Jacobian without a fold.  Start at a Hopf point
(orbit x_H + ε Re(q e^{iωt}) from the critical eigenvector q) or at a given
orbit (e.g. :func:`mtb_mbs.stability.periodic.find_periodic_orbit`).

Modules: ``problem`` (ContinuationProblem, ContinuationError), ``options``
(ContinuationOptions), ``corrector`` (predictor and corrector conditions),
``detection`` (test-function sign changes, secant refinement), ``equilibria``
(:func:`continue_equilibria`), ``cycles`` (:func:`continue_cycles`).
"""
from __future__ import annotations
from __future__ import annotations

from mtb_mbs.stability.continuation.problem import ContinuationError, ContinuationProblem
from mtb_mbs.stability.continuation.options import ContinuationOptions
from mtb_mbs.stability.continuation.corrector import CORRECTORS
from mtb_mbs.stability.continuation.equilibria import continue_equilibria
from mtb_mbs.stability.continuation.cycles import continue_cycles, continue_cycles_shooting
from mtb_mbs.stability.continuation.cycles_collocation import (Collocation, CollocationOrbit,
                                                               continue_cycles_collocation,
                                                               solve_orbit)

__all__ = ["ContinuationError", "ContinuationProblem", "ContinuationOptions", "CORRECTORS",
           "continue_equilibria", "continue_cycles", "continue_cycles_shooting",
           "continue_cycles_collocation", "Collocation", "CollocationOrbit", "solve_orbit"]
