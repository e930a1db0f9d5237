"""File formats in and out, one module per family (like trimesh's ``exchange/``).

- :mod:`ompl_slip.exchange.mesh`: triangle meshes (anything trimesh reads), their rasterisation,
  and rasters written back as meshes.
- :mod:`ompl_slip.exchange.dem`: DEM rasters (``.npy`` arrays and GeoTIFF).
"""
