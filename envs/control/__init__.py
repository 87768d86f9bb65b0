"""The leg command pipeline: attitude targets -> feasible set -> speed and Newton–Euler limits ->
inverse kinematics -> servo set-points (``commander``, compiled in ``kernel``)."""
