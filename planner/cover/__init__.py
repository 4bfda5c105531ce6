"""Selecting near-minimal probe subsets: convex set cover solved as a hitting set.

A subset C of candidates meets a target Gamma* when ``Gamma(S_C) <= Gamma*``. By
homogeneity that holds iff every unit direction w (in the m-norm) is *hit*:

    max_{k in C} |g_k . w| >= rho,   rho = 2 eps / Gamma*,

so C is a hitting set of the ranges ``R_w = {k : |g_k . w| >= rho}`` (thesis section
7; a probe's +-g pair is one element). The range space is infinite, but a violated
range is found exactly: a vertex v of S_C with ``||v||_m > Gamma*`` gives the
direction ``w = v / ||v||_m``, which no member of C hits. Every cover returned here is
certified that way, by a hull of its own gradients, never by a direction grid. All of
it is generic in the dimension d of the gradients (3 for planar poses).

Methods
-------
``bg`` (:mod:`planner.cover.bg`)
    Bronnimann-Goodrich iterative reweighting: draw a weighted net of the guessed size
    c; while some range misses it, double the weights of that range's elements; grow c
    when the rounds allowed for it run out. After a success, search downward (nets one
    smaller, from the concentrated weights), then take the smallest certified subset
    of the final net. Each round is linear in n (vectorized); the net-local steps do not
    depend on n.
``greedy`` (:mod:`planner.cover.greedy`)
    Classic greedy set cover over the ranges discovered so far, refined lazily.
``exact`` (:mod:`planner.cover.exact`)
    Minimum count (or cost) by MILP (HiGHS), with one covering row per direction,
    rows generated lazily from the hull of each solution, and the proven bound as a
    row of its own. Stops at a budget of MILP nodes (deterministic) or at the time
    limit (the user's safety net, said in the notes) with its best certified cover
    and the proven lower bound.
``auto`` (:mod:`planner.cover.auto`)
    The best of those, exact within a node budget, so the same input gives the same
    plan on a loaded machine. Fixed-k searches are in :mod:`planner.cover.fixed_k`.

In 5 or more dimensions a hull of a net costs milliseconds (hundreds of vertices in
6-D), so a missed range is first sought without one: the known ranges, then a vertex
walk on the net's polytope toward larger norms (:mod:`planner.cover.separate`); the hull
is computed only when these find nothing, and only a hull certifies. Below that (planar
poses) the hull comes first and every cover is as it was.

Large sets (above :data:`planner.cover.large.LARGE_ABOVE` probes) never build the hull
of every candidate: Gamma_all comes from cutting planes (exact; a few passes over the
candidates), and ``auto`` solves on a pool of the strongest candidates along the hard
directions plus the cutting-plane core, then improves the better cover by 2-for-1
swaps (:mod:`planner.cover.swap`); the lower bound is priced against every candidate.

Elements may be groups of probes chosen all-or-none (a scanning beam array), and may
carry costs; greedy and exact minimize total cost, bg uses costs as tie-breakers.

Examples
--------
>>> import numpy as np
>>> from planner.cover import CoverProblem, solve
>>> G = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.7, 0.7, 0]], float)
>>> problem = CoverProblem(G, eps=0.5)
>>> round(problem.gamma_all, 6)   # the fourth probe cuts no vertex of the farthest
1.732051
>>> result = solve(problem, problem.gamma_all * 1.01, method="exact")
>>> result.elements.tolist(), result.count, float(result.lower_bound), result.optimal
([0, 1, 2], 3, 3.0, True)
"""

from planner.cover.auto import EXACT_LIMIT, METHODS, solve
from planner.cover.bg import bronnimann_goodrich
from planner.cover.exact import exact
from planner.cover.fixed_k import best_with_k
from planner.cover.greedy import greedy
from planner.cover.problem import CoverProblem, CoverResult
from planner.cover.subsets import smallest_subcover

__all__ = [
    "CoverProblem",
    "CoverResult",
    "METHODS",
    "EXACT_LIMIT",
    "solve",
    "bronnimann_goodrich",
    "greedy",
    "exact",
    "best_with_k",
    "smallest_subcover",
]
