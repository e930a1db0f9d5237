"""OMPL side of ompl-slip: pure-Python planners for what the ompl wheel cannot build or run.

Modules
-------
python_planner
    Shared base of the Python control planners (seeded sampling, tree arrays, goals, paths).
sst, pdst, syclop
    SST (Li, Littlefield & Bekris 2016), PDST (Ladd & Kavraki 2004), SyclopRRT / SyclopEST
    (Plaku, Kavraki & Vardi 2010) as ``ob.Planner`` subclasses.
native
    Run-time detection of what the installed wheel can do natively.

Nothing is imported here eagerly, so that importing :mod:`ompl_slip` does not import OMPL.
"""
