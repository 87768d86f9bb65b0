"""The robot in MuJoCo: its parameters (``params``), the closed-chain leg bodies (``leg_model``),
the four-leg model (``model``), terrain and the compiled base observation (``sensing``)."""
