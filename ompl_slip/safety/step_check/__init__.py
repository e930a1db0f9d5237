"""The step check: one propagation step of the rover and a sound, tight bound of its risk.

Nothing here imports OMPL (the hot path only calls an SE2 state's ``getX``/``setXY``...).

- :mod:`~ompl_slip.safety.step_check.kernels`: the arithmetic in plain Python, the definition (used
  by the tests and when no compiler was available at install time);
- ``_fast.c``: the same, compiled, behind one interface (:mod:`~ompl_slip.safety.step_check.hot_path`:
  named model fields passed by keyword, a :class:`StepRecord` per step, one record store design).

What a step's bound covers, and why it holds
--------------------------------------------
A step drives the constant wheel speeds (omega_l, omega_r) for ``duration`` s from a start
pose; the propagator integrates it exactly: an arc (with ``propagator="slip"`` the slip of the
start cell, held over the step, tilts and scales the body velocity, which is still an arc, of
the velocity direction turning at the yaw rate). Along the step the rover is somewhere on that
arc with a travel heading in the interval the yaw sweeps (less than half a turn, W). The risk
at a point is the model evaluated on the *ground under that point* (the source surface: a mesh
face, the DEM's surface between posts, or the footprint's fitted plane; :mod:`ompl_slip.ground`),
at the step's speed. The checker never reads the source: each raster cell k carries the polar
boxes of a few parts of its ground set (:attr:`ompl_slip.Terrain.ground_sets`, ``Model.slots``
rows per cell of the table), every ground gradient of the cell in one of them (the proof is in
:mod:`ompl_slip.ground`): part p has slopes in [gamma_lo, gamma_hi], azimuths within hw of a
centre az_kp. Point 2 below bounds the risk over one part's box; the cell's bound is the largest
over its parts (every ground of the cell is in one, so that is at least the risk on all of it).

1. *Cells.* The arc lies inside its axis-aligned bounding box: the hull of its two ends and of
   the points where its velocity points along an axis (those inside the swept directions).
   Every point of the step is therefore in one of the cells meeting that box (padded by
   1e-9 m against rounding, and by the sagitta bound ``L |dtheta|`` for the arcs integrated as
   straight lines). A step shorter than a cell meets at most 2 x 2 cells; a step of k cells
   at most (k+1)^2: O(1).
2. *Headings and grounds, in one part of a cell.* With ``delta`` the travel heading minus a ground
   plane's uphill azimuth (:mod:`ompl_slip.safety.risk_table`), ``s = A ts cos(delta) + a5`` and
   ``beta = B tb w(delta) + b5`` with ``w(delta) = sign(cos delta) |sin delta|`` (``ts, tb`` are
   constant: the control is; A, B are the plane's amplitudes, monotone in its slope, so in
   [A_lo, A_hi] and [B_lo, B_hi] over the box's slopes). Measured from the box's centre az_kp,
   delta of any ground of the part and any swept heading lies in the swept arc widened by hw
   at both ends: an arc of W + 2 hw (all of the circle when that is pi or more). Over that arc
   ``cos(delta)`` takes exactly the interval between its values at the arc's ends, widened to
   1 if the arc contains delta = 0 and to -1 if it contains pi; ``w(delta)`` is continuous
   except at +-pi/2, where it jumps between +1 and -1, and its range lies between its end
   values, widened to 0 at delta = 0 or pi (its local extremes there) and to [-1, 1] if the arc
   contains +-pi/2. So (A, cos delta) lies in a rectangle, and ``A cos(delta)`` between the
   smallest and largest product of its corners (a product is bilinear: its extremes over a
   rectangle are at corners); likewise ``B w(delta)``. ``R_s = max(s / s_up, -s / s_low)`` and
   ``R_beta = |beta| / beta_th`` are convex (piecewise linear) in s, beta, and a convex function
   of one variable over an interval is largest at an end of it: the largest of the risks at the
   four corners is a bound on every ground of the part at every swept heading, and it is exact
   where the part holds one plane (A_lo = A_hi, hw = 0: the supremum where w jumps). The largest
   over the cell's parts bounds every ground of the cell; it is exact where each part holds one
   plane (a cell of one, two or three faces, a declared triangulation's patch).
3. The bound is the largest of these over the box's cells: at least the risk at every point of
   the step, including its first instant (start pose, start heading, new control: Algorithm
   1's new control seen at the old pose) and its end (the paper's check of the new state with
   its control). The kink of ``|beta|`` on the fall line (beta = b5 at delta = 0 or pi) is the
   w = 0 case of 2. A step whose box leaves the bounds or the raster, or meets an untraversable
   cell, is rejected.

Under declared input errors (:mod:`ompl_slip.safety.uncertainty`) the risk at a point is the larger of
the exact one and a moment bound of the CVaR of the realised factors (docs/uncertainty.md): each
cell's rows keep its own ground set (each part), and a second array of six moment values per cell (the range
of the slip amplitude's mean and its variance bound, the same for the slip angle's) is read with
the ranges of cos(delta) and w(delta) computed above (their squares' extremes too) and the step's
speed (:func:`~ompl_slip.safety.step_check.kernels.moment_risks`): every ingredient is bounded over the
cell's ground set (the moments over the union of its parts) and the swept headings, so the step's bound is at least the point value at each
of its points. The cost per cell is a few more flops and one tanh; ``tests/step_check`` compares
the compiled and Python kernels under errors and samples steps on a rotated ramp and on rough
ground against the point value on the source plane.

The slack left is that every cell of the box is evaluated with the whole heading arc and all
of its ground (faces of the cell the step does not touch included), and that the box may
include cells the arc misses near its corners. On a uniform slope a straight step is checked
exactly. ``tests/step_check`` samples random steps on every shipped terrain and compares the
models evaluated densely along each step *on the source surface* with the bound;
``tests/ground/test_ground.py`` checks the boxes against the source at random points of terrains whose
creases cross cells (rotated and offset ramps, DEMs with both triangulations, footprints).

With a footprint on a DEM a cell's parts are the boxes of the footprint's fitted gradient at
sub-cell corners (exact integrals) widened by its proven curvature across a sub-cell, by quarter of
the cell (or, for "any", by quadrant of the cell's box), intersected with the hull of the gradients within R
(:mod:`ompl_slip.ground.footprint`): every fitted plane at every rover position in the cell is in
one part, so point 2 applies to them unchanged; ``tests/ground/test_footprint.py`` checks the exact
fitted gradient at random positions against them.
"""

from ompl_slip.safety.step_check.hot_path import PyHotPath, hot_path
from ompl_slip.safety.step_check.kernels import Model, StepRecord

__all__ = ["Model", "PyHotPath", "StepRecord", "hot_path", "kernels"]

from ompl_slip.safety.step_check import kernels  # noqa: E402 (re-exported module)
