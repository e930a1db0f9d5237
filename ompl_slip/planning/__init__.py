"""The planning problem and its outcome: ``Problem``, ``PlanResult``, steering between poses and the path optimiser (no OMPL here; the OMPL side is ``ompl_slip.ompl``)."""
