"""Learning the soil while driving: a truth world, the online estimator, and the drive / re-check / re-plan loop."""
