"""The ground a terrain stands for: its source surface, and what each raster cell may hold of it.

A :class:`~ompl_slip.Terrain` is a raster of cells with one plane each (its *nominal* plane, what
:meth:`Terrain.slope` answers). The ground the user gave is finer: a mesh's faces, or the surface
a DEM's posts stand for. This package keeps that source and answers two questions about it:

- ``gradient_at(x, y)``: the source's gradient (dz/dx, dz/dy) under points, for verification;
- ``cell_parts(terrain geometry, reference azimuth, radius)``: for every raster cell, a *polar
  box* ``[gamma_lo, gamma_hi] x [az_lo, az_hi]`` (slope magnitude, uphill azimuth) that contains the slope and azimuth of the ground everywhere in the cell (dilated by
  ``radius`` for the footprint definition), and the polar boxes of a few *parts* of that set
  (at most :attr:`Ground.parts`), every ground gradient of the cell in one part's box. The step
  check, the lower bound and the risk map take the worst case over the parts' boxes
  (:attr:`Terrain.ground_sets`; the risk map's safe bands alone over the whole box,
  :attr:`Terrain.slope_sets`: never less safe than the checker).

Why parts: one polar box of two faces joins the steeper face's slope with the other face's
azimuth (and every azimuth between), a plane that is not there; the risk over it can be far above
the risk on either face. A part per face (a mesh cell's first three faces one each, the rest
together), per triangle of a declared triangulation (one gradient each: the check is exact on
them), per quarter of a DEM patch's gradient box (the bilinear patch and "any" surface: a
quarter's gradients span half the box's range in gx and in gy), or per quarter-patch a cell
centred on a post meets, bounds the same ground with boxes that hold only what is there.

The ground definition
---------------------
*Mesh.* The ground under a point is the highest face whose x-y projection contains it (what a
vertical ray hits first). A cell's set is every face with |n_z| > TOL.zero whose projection
meets the cell's interior (creases on a cell edge do not leak into the neighbour). A cell is
ground only if its centre and its four corners are on the mesh (a convex hole-free mesh is then
covered over the whole cell; a hole smaller than a cell that touches none of them is caught by
the verification, not by the raster), and if no wall or step meets its closed square
("Continuity" below).

*DEM.* Posts sit at the file's pixel centres. A DEM's raster (``Terrain.from_dem``,
``from_heightmap``, ``load``) has a cell per patch between four posts (cells aligned to the
patches, covering the posts' hull: one patch each, its whole box, in four quarter parts);
``Terrain(heights)`` keeps the heights as its own cell centres, the posts, and each of its cells
meets a quarter of up to four patches. Between four posts the ground is any surface that
is linear along the patch's edges: the bilinear patch, or either triangulation. The bilinear
patch's gradient over the patch is the box ``gx in hull(gx on the two x-edges), gy in hull(gy on
the two y-edges)``, and both triangulations' gradients are corners of that box, so the box's
corners span all three. A cell meets up to four patches; its set is the union of their boxes
(on the raster whose cells are centred on the posts, a quarter of each: there the corner made of
the two edges away from the post is not reached, and each quarter gives the triangle of the
other three; :meth:`DemGround._post_cell_sets`).
Beyond the outermost posts (the outer half cell of a raster centred on them) the ground keeps the gradient of the
nearest point of the posts' hull (the edge patch's box covers it). A patch with a missing post
(NaN) has no ground: a cell that meets one is not traversable.

*Footprint* (``footprint=(length, width)``, R = hypot / 2): the rover rests on the plane fitted
by least squares to the ground within R of its centre. For a continuous z over a full disc D
around p, integration by parts gives that fit's gradient as a weighted mean of the ground's
gradient: ``g_fit = int_D w grad z dA / int_D w dA`` with ``w = R^2 - |x - p|^2 >= 0`` (from
``int_D z (x - p) dA = int_D (R^2 - |x - p|^2) / 2 grad z dA``, the boundary term vanishing where
w = 0). That is the definition used (where part of the disc has no ground, the mean over the part
that has). It is a convex combination of gradients of the ground within R of p, so for p in a cell
it lies in the convex hull of the set of the cell dilated by R: the polar box of that hull is the
cell's set. :meth:`Ground.footprint_gradient_at` evaluates it by quadrature (positive weights: a
convex combination too, so the same box holds it). On a DEM the set is narrowed from the fitted
plane itself (:mod:`ompl_slip.ground.footprint`): its exact value at sub-cell corners (exact
integrals per patch; the weight of the squares on the circle bounded), each sub-cell's set the
box of its corners' widened by the plane's proven curvature (``|g''| <= 8 rho / R^2``),
intersected with the hull's box.

Continuity: walls and steps
---------------------------
A rover climbs no step and drives through no wall. On a mesh the ground can jump: a vertical
face (the side of a box, a thin wall) has no area from above, and a face can end above or below
another (a step, the edge of an overhang). Let B, the *breaks*, be the x-y projections of

- every vertical face (``|n_z| <= TOL.zero``), and
- every *step edge*: an edge of a face F that no other face continues (no face G on the other
  side of the edge that has the same edge in 3-D, vertices welded within ``TOL.ground_weld``)
  and that another face's projection meets anywhere but at an end vertex the two share (a face
  beyond the edge at another height). A free edge that nothing else meets is the ground's own
  border (a hole, the mesh's edge): there is no ground beyond, which the cell rule above and
  verification's "no face under the point" already refuse.

*Claim.* The top surface z(x, y) (the highest face over the point) is continuous, on the points
that have ground, at every point p not in B; so is every sheet of faces that continue each other
(the floor under a bridge, the deck above it). *Proof.* Only the faces whose closed projection
contains p matter near p (the others are at a positive distance), each a plane continuous on
its triangle, so limsup z(q) <= max_F z_F(p) = z(p) as q -> p. If p is on no free edge, take a
top face F at p: every face edge through p is continued by a face on its other side at the same
3-D points, so walking round p from F across those edges gives faces whose wedges at p follow
each other and, faces being finitely many, close the full turn: a continuous sheet through
(p, z(p)) over a whole neighbourhood of p, hence liminf z(q) >= z(p). If p is on a free edge e
that is not a step edge: inside e, no other face contains p (it would meet e), so near p the
ground is F alone; at an end vertex of e every other face containing p shares that vertex, so
all of them have the height z(p) there. Either way z(q) -> z(p). A path that avoids B is
therefore a continuous curve on continuous ground, on whichever sheet the rover is.

*The rule.* A cell whose closed square (the footprint definition: dilated by R, as the sets are)
meets B is not traversable (its set is NaN): for the checker, the risk map and the lower bound
alike. Closed, so that a wall exactly on a cell edge removes both cells; clipped to the raster's
own extent, since nothing on or beyond its border is driven over. A path the checker accepts
stays in traversable cells, so it never meets B. Breaks lie on faces' edges and vertical faces,
so a mesh without vertical faces whose faces continue each other (any welded or unwelded
triangulation of a continuous surface) has none: no cell changes.

*Verification* asks :meth:`Ground.continuous` between consecutive samples: no break within the
sagitta of the arc the rover drives between them (plus R with a footprint) of their chord, and
the height change no larger than ground at the model's steepest slope allows over the arc's
length (a face too steep to drive but too narrow for any sample to land on). A sample after a
break has infinite risks; :class:`~ompl_slip.motion.trajectory.Verification` names the first.
An overhang is one ground per cell to the raster: the set of a cell under a bridge holds the
floor's faces and the deck's, and the deck's outline is a break for both, so the rover neither
drives off the deck nor under its edge; verification takes the worse risks of the top face and
of the faces under it (:meth:`Ground.lower_gradients_at`).

The polar box of a set of gradients
-----------------------------------
For gradients g_k (|g| = tan(slope)) the box is: ``gamma_hi = atan(max |g_k|)``;
``[az_lo, az_hi]`` = ``az_ref +`` the range of ``angle(g_k) - az_ref`` (wrapped to (-pi, pi]) over
the non-level ones (level gradients have no direction and only lower gamma_lo; a range of pi or
more becomes the whole turn); ``gamma_lo = atan(min |g_k| cos(span / 2))`` with span the angular
extent of the g_k, or 0 when span >= pi. The last is the distance from the origin to the convex
hull of the g_k: the hull lies in the sector they span and on the far side of the chord at
``min |g_k| cos(span / 2)`` from the origin (every g_k does, and that half-plane is convex). So the
box contains the hull, hence every g_k and every convex combination of them.

The parts of a set
------------------
A part is a subset of a cell's ground gradients; the parts cover them (every gradient of the
cell's set is in at least one part), and each part gets the polar box above of what it holds
(so the box holds the part's hull: a part that is a quarter of a patch's gradient box is given
its four corners, the box's corner, its edges' midpoints and centre; gx is linear in v and gy in
u across the patch, so a quarter of the patch has its gradients in that quarter box). Where a
part would be given more than it may hold (a fourth face, a fifth patch) the rest goes into the
last part, whose box then holds all of it: sound, only less tight. The footprint's hull is one
part (its fitted planes are convex combinations across faces, so the hull cannot be split); on a
DEM the narrowed set has four, by position: the boxes of each quarter of the cell (every rover
position is in one), or for "any" the quadrants of the cell's box round its centre (every fitted
gradient of the cell is in one).

Modules: :mod:`~ompl_slip.ground.base` (the base class, the polar box of a set of gradients, the
raster's own planes), :mod:`~ompl_slip.ground.dem` (a DEM's posts and the surfaces between them),
:mod:`~ompl_slip.ground.mesh` (a mesh's faces).
"""

from ompl_slip.ground.base import Ground, RasterGround, polar_box
from ompl_slip.ground.dem import DemGround
from ompl_slip.ground.mesh import MeshGround

__all__ = ["DemGround", "Ground", "MeshGround", "RasterGround", "polar_box"]
