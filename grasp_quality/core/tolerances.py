"""
Numerical tolerances of the force-closure tests, kept in one place.

Every decision of the force-closure tests near zero goes through one of these values, so the
documentation (``docs/conventions.md``, section *Tolerances*) and the tests refer to the
same numbers.
"""

#: A contact normal shorter than this is a zero vector, not a direction (invalid input).
ZERO_NORMAL_TOL = 1e-12

#: Relative singular-value threshold for rank decisions: a singular value below
#: ``RANK_TOL * max(1, largest singular value)`` counts as zero.
RANK_TOL = 1e-9
#: The batched engine takes a rank from a pivoted QR instead of an SVD only when the QR's
#: bounds put the singular values this factor clear of the ``RANK_TOL`` threshold on both
#: sides; anything closer goes to the SVD, so the rank is the SVD's either way.
RANK_CERTAINTY = 1e3
#: ... and it takes the QR's normal of a span one short of full only when the next
#: singular value is below ``ALIGNMENT_TOL`` times the last counted one.  That bounds the
#: angle to the SVD's normal, and the change it makes to a decisive quantity, by
#: ALIGNMENT_TOL, a thousandth of MARGIN_TOL.
ALIGNMENT_TOL = 1e-10

#: Largest magnitude accepted for a point coordinate, a normal component, a torque-origin
#: coordinate or a friction coefficient; larger finite values are an InvalidGraspError.
#: The wrenches square these numbers (a normal's length, the torque scale r, the norms of
#: the rank tests): with every input at most 1e150, each square is at most ~1e301 and a
#: sum of 1e5 of them stays below 1e306, clear of float64's 1.8e308, where it would
#: overflow to inf and the verdict be noise.  1e150 is beyond any physical grasp in any
#: unit (the observable universe is about 1e27 m).
MAGNITUDE_LIMIT = 1e150

#: Half-width of the band around the force-closure boundary in which a verdict is
#: *marginal*.  It is applied to dimensionless margins: ``N * t*`` for the exact test
#: (``N`` primitive wrenches, so ``N * t*`` is 1 for the best possible grasp),
#: ``1 - z*`` for ray shooting, ``epsilon`` for Ferrari-Canny and the normalised
#: decisive quantity of the central-axis completion step for P3/P4.
#: Marginal grasps are reported as *not* force closure.
MARGIN_TOL = 1e-7

#: An LP coefficient counts as *positive* (part of the support used by Prop. 5) when it
#: exceeds ``SUPPORT_TOL`` times the largest coefficient of the solution.
SUPPORT_TOL = 1e-9

# The compiled simplex of the batched engine (grasp_quality.core.simplex).

#: Phase-1 optimum (sum of artificials) above which an LP is infeasible, relative to
#: ``max(1, |b|_inf)``.
FEASIBILITY_TOL = 1e-9

#: Smallest tableau entry accepted as a pivot in the ratio test.
PIVOT_TOL = 1e-11

#: A reduced cost below ``-REDUCED_COST_TOL`` lets its column enter the basis.
REDUCED_COST_TOL = 1e-10

# Ferrari-Canny epsilon's compiled search and decisions (grasp_quality.core.inner_hull,
# grasp_quality.core.epsilon_kernel).

#: The search for the facet nearest the origin stops when its upper and lower bounds on
#: epsilon are within this fraction of epsilon: a tenth of the 1e-9 to which the compiled
#: epsilon must equal qhull's.
NEAREST_FACET_TOL = 1e-10
#: A point lies beyond a hyperplane through wrenches when it is farther than this times the
#: wrenches' scale (their largest absolute entry) past it: well above the rounding of a
#: 6-term dot product, far below any margin.
VISIBLE_TOL = 1e-13
#: A hyperplane through D wrenches is not determined when the pivoted elimination of their
#: differences meets a pivot below this times the first.
DEGENERATE_TOL = 1e-14
#: The compiled epsilon decides a grasp only when its decisive distance (epsilon, or how far
#: the origin lies beyond a facet) is clear of ``MARGIN_TOL`` times the scale by this
#: fraction; nearer, qhull decides, so rounding cannot put the two paths on different sides.
DECISION_CLEARANCE = 1e-6

#: The robustness sampler's separating plane (:mod:`.separating_plane`) certifies a sample
#: only when every contact's friction cone clears it by this fraction of the sizes the
#: plane's contact vector is made of.
PLANE_CLEARANCE = 1e-6
#: The robustness sampler takes P3's verdict from the exact margin only when its bound on
#: the moments of Prop. 5's one-sided test exceeds MARGIN_TOL by this factor (for the
#: rounding of the bound and of the span's normal).
SETTLING_FACTOR = 10.0
