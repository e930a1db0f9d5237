"""The rover and its motion: Eq. 14's kinematics, exact arcs, control conventions, and the independent re-simulation of any path."""
