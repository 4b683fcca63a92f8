"""contactmip: contact-aware robot planning and control with mixed-integer optimisation, after
R. Deits, "Learning Contact-Aware Robot Controllers from Mixed Integer Optimization" (MIT, 2019).

Layers, top to bottom; each package imports only what its arrow lists (the real graph, read
from the code by tests/test_layers.py, which also forbids module cycles):

    app        -> viz, lvis, footsteps, uav, contact, geometry, mip, errors
    viz        -> lvis, footsteps, geometry, errors
    lvis       -> contact, mip, errors, outcome
    footsteps  -> geometry, mip, errors, outcome
    uav        -> geometry, mip, errors, outcome
    contact    -> mip, errors, outcome
    geometry   -> mip, errors, outcome
    mip        -> errors, outcome
    errors, outcome: the root modules (outcome -> errors)

footsteps, uav and contact are one layer: none imports another.

- ``mip``: the model (variables, linear rows, cones, convex quadratic cost), ``implies`` and
  complementarity by big-M from interval bounds (eqs. 2.1, 5.6-5.7), back-ends, results that
  re-check themselves, our branch and bound (``mip.bnb``), and the Clarabel and HiGHS adapters
  every package solves its convex problems through (``mip.adapters``).
- ``geometry``: polytopes, ellipsoids, IRIS regions and their seeding (3.2.1), heightmaps and safe
  terrain regions (2.3, 4.1.1).
- ``contact``: contact models (cart-pole with walls, planar humanoid, 5.2.1), one-step linear
  complementarity systems (eqs. 5.1-5.3), the LCP simulator, LQR, MIQP horizon rows (eq. 5.4).
- ``footsteps``: the mixed-integer footstep planner (chapter 2, eqs. 2.1-2.10).
- ``uav``: piecewise polynomials inside convex regions for all time (chapter 3, eqs. 3.1-3.19),
  min-snap smoothing, differential flatness.
- ``lvis``: interval samples, the interval loss (eq. 5.10), DAgger, the one-step controller and
  the evaluation grid (5.3-5.4).
- ``viz``: matplotlib figures of the results above; it solves and simulates nothing.
- ``app``: every ``contactmip`` command and the demo (``python -m contactmip``).
- ``errors`` (``ContactMipError``, ``InputError``) and ``outcome`` (status, gap, check report).
"""
__version__ = "0.1.0"
