"""How the rig moves: the Pinocchio reference path, the batch path, the hot path, points, optics."""
