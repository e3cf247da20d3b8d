"""evolver_wrap: viscous-froth simulations of 2D foams through Surface Evolver.

Conventions (dimensionless, as in Vitasari & Cox): channel walls at y=0 (the lens's
wall) and y=H; flow in +x; film tension 1; drag coefficient 1.
"""

__version__ = "0.1.0"
