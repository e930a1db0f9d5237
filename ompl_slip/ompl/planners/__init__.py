"""The planners this package adds to OMPL's, and their helpers (OMPL's ``control/planners/``).

Modules
-------
python_planner, nearest, sampling
    The base of this package's Python control planners (``solve()`` and its bookkeeping), their
    nearest-neighbour index in OMPL's SE2 metric, and their seeded draws.
sst, pdst, syclop
    SST (Li, Littlefield & Bekris 2016), PDST (Ladd & Kavraki 2004), SyclopRRT / SyclopEST
    (Plaku, Kavraki & Vardi 2010) as ``ob.Planner`` subclasses, where the wheel has none.
objectives
    SST's optimisation objectives (time, time + risk).
optimal
    Steered RRT*: OMPL's geometric optimal planners over SE2 with each motion steered and driven
    through the checker (the registry's asymptotically optimal planner, time objective).
speed_control
    ``PlanningOptions(control="safe_speed")``: controls that follow the safe speed limit.
"""
