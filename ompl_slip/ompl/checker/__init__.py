"""The checker: what the project exists to provide, as OMPL objects.

Modules
-------
validity
    :class:`~ompl_slip.ompl.checker.validity.SlipRiskValidityChecker`: the state validity checker
    and the rover's state propagator over the precomputed risk table (``ompl_slip`` exports it).
embedding
    ``checker.wrap`` for a user's propagator and control convention; verification of a user's
    ``oc.PathControl``.
stepper
    The checker's step check as a plain callable (for the path optimiser and the steering).
"""
