"""porodolfinx: active porous media (an elastic, muscle-driven matrix in an incompressible fluid).

Implements the model of Farkhutdinov, Gay-Balmaz and Putkaradze, "Actively deforming
porous media in an incompressible fluid: a variational approach".
"""

__version__ = "0.1.0"
