"""How sure: the first-order uncertainty of image and ground quantities, checked by Monte Carlo.

Every input (the body's attitude, position, velocity and rates; the gimbal's angles and rates;
the camera's intrinsics and distortion; the target; the ground's height; the pixel) may carry
a covariance (:class:`InputErrors`, :mod:`.inputs`: the blocks, their frames and units). The
outputs' covariances are J Sigma J^T with exact Jacobians: forward-mode automatic
differentiation (:mod:`.jet`) through the configuration core's own arithmetic and the lens
models', Pinocchio's frame Jacobians and velocity derivatives between (:mod:`.chain`), and the
implicit function theorem where the result is solved for (the lens's inverse, the aim). Each
input block's contribution is the error budget (:mod:`.propagate`); :mod:`.monte_carlo`
samples the inputs (:mod:`.sampling`) through the batch path, and :mod:`.agreement` says where
first order breaks down.

* :func:`pixel_uncertainty` (:mod:`.image`): a world point's pixel and pixel velocity;
* :func:`locate_uncertainty` (:mod:`.ground`): the ground point a pixel sees, its ground
  ellipse (:mod:`.ellipse`) and its latitude and longitude;
* :func:`aim_uncertainty` (:mod:`.aim`): the aim's angles and rates.
"""

from .agreement import Agreement, compare
from .aim import AimUncertainty, aim_uncertainty
from .ellipse import GroundEllipse, ellipse_of
from .ground import GroundUncertainty, locate_uncertainty
from .image import PixelUncertainty, pixel_uncertainty
from .inputs import InputErrors, errors_from_mapping
from .monte_carlo import monte_carlo_locate, monte_carlo_pixel
from .propagate import Propagated

__all__ = [
    "Agreement",
    "AimUncertainty",
    "GroundEllipse",
    "GroundUncertainty",
    "InputErrors",
    "PixelUncertainty",
    "Propagated",
    "aim_uncertainty",
    "compare",
    "ellipse_of",
    "errors_from_mapping",
    "locate_uncertainty",
    "monte_carlo_locate",
    "monte_carlo_pixel",
    "pixel_uncertainty",
]
