"""Pilot identification from tracking runs: describing function, remnant, fitted pilot model.

Pure numerics (numpy, scipy): records in, estimates out. :mod:`.spectra` estimates the
describing function H = U/E at the forcing lines of a periodic task (with its variance
from the remnant and the coherence), :mod:`.model` describes the models (any pitl pilot
kind with an exact delay ``tau``, optionally ``+nms``), :mod:`.fitting` fits them and checks
them in the time domain (VAF).

Examples
--------
>>> import numpy as np
>>> t = np.arange(6000) / 100.0
>>> w = 2 * np.pi / 60 * np.array([3, 7, 13, 23, 37, 61])
>>> e = np.sin(np.outer(t, w) + np.arange(6)).sum(axis=1)
>>> u = 0.5 * np.roll(e, 20)  # a periodic record of u = 0.5 e(t - 0.2 s)
>>> df = describing_function([Record(t, e, u)], [w])
>>> result = fit(df, PilotModel("P-TD"))
>>> round(result.params["Kp"], 6), round(result.params["tau"], 6)
(0.5, 0.2)
"""

from .fitting import FitResult, fit, identify, predict, vaf
from .model import FIT_BOUNDS, NMS_PARAMS, PilotModel
from .spectra import DescribingFunction, Record, Window, common_period, describing_function

__all__ = [
    "FIT_BOUNDS",
    "NMS_PARAMS",
    "DescribingFunction",
    "FitResult",
    "PilotModel",
    "Record",
    "Window",
    "common_period",
    "describing_function",
    "fit",
    "identify",
    "predict",
    "vaf",
]
