"""The ground as a raster: ``Terrain`` and everything that builds it.

Modules
-------
terrain
    :class:`~ompl_slip.terrain.terrain.Terrain`: meshes, heightmaps and DEMs as a regular raster
    of planes, built once and queried in O(1) (``from ompl_slip.terrain import Terrain``).
raster
    Pure array functions on the raster: gradients, normals, slopes, headings.
rasterize
    Triangle rasterisation in numpy: the top surface of a mesh seen from above.
loading
    Which reader a terrain source goes to, the raster's geometry and its memory.
georef
    Where a terrain sits on its body: its CRS and map coordinates.
synthetic
    Generated terrains whose creases cross cells (the grounds the checker is proven on).
scenarios
    The shipped scenarios: terrains with their start, goal and goal tolerance (package data).
"""

from ompl_slip._compat import module_getattr

__getattr__, __dir__ = module_getattr(__name__)
