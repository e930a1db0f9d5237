"""File formats in and out, one module per family (like trimesh's ``exchange/``).

- :mod:`ompl_slip.exchange.mesh`: triangle meshes (anything trimesh reads), their rasterisation,
  and rasters written back as meshes.
- :mod:`ompl_slip.exchange.dem`: DEM rasters (``.npy`` arrays, and everything GDAL reads through
  rasterio: GeoTIFF, PDS3, ISIS3, VRT...), windows, CRS.
- :mod:`ompl_slip.exchange.geojson`: a plan's path as GeoJSON in the DEM's map CRS.
"""
