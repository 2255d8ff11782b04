"""The arithmetic of :mod:`gimbalpin.flight.log_errors`: each logged accuracy as a covariance.

What each field means, with its sources, is :mod:`gimbalpin.flight.log_errors`'s docstring; here
are the formulas it names, each on arrays of M samples, giving (M, 3, 3) covariances in
gimbalpin's frames (W east-north-up, B FLU), and the resampling onto the series' times.
Nothing here reads a file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..conventions import R_ENU_NED, R_FLU_FRD
from ..errors import InputFileError

__all__ = ["Found", "accuracy_enu", "diagonal", "ekf_horizontal", "enu_of_ned", "flu_of_frd",
           "full_from_rows", "kept_times", "resample", "rotated", "speed_cov"]


@dataclass
class Found:
    """One block's covariances on the series' N times, and where they came from.

    Attributes:
        cov: (N, 3, 3) covariance in the block's frame (:mod:`gimbalpin.uncertainty.inputs`),
            NaN where the log gives none (outside its samples' span, or not logged there).
        source: the message and fields read, and what they mean.
        frame: the attitude block's tangent space ("world" or "body"); "" for other blocks.
    """

    cov: np.ndarray
    source: str
    frame: str = ""


def diagonal(var: np.ndarray) -> np.ndarray:
    """(M, 3, 3) diagonal covariances of (M, 3) variances."""
    var = np.asarray(var, dtype=float)
    out = np.zeros((len(var), 3, 3))
    out[:, [0, 1, 2], [0, 1, 2]] = var
    return out


def enu_of_ned(cov_ned: np.ndarray) -> np.ndarray:
    """(M, 3, 3) C Sigma C^T, C = R_ENU_NED: a covariance of NED components in W's ENU axes.

    A diagonal (var_N, var_E, var_D) becomes diag(var_E, var_N, var_D), exactly (C permutes
    and negates; a sign does not change a variance, and a covariance changes sign with it).
    """
    return R_ENU_NED @ np.asarray(cov_ned, dtype=float) @ R_ENU_NED.T


def flu_of_frd(cov_frd: np.ndarray) -> np.ndarray:
    """(M, 3, 3) C Sigma C^T, C = R_FLU_FRD: a body FRD covariance in B's FLU axes."""
    return R_FLU_FRD @ np.asarray(cov_frd, dtype=float) @ R_FLU_FRD.T


def rotated(R: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """(M, 3, 3) R Sigma R^T: a covariance of components in frame B expressed in A (R = R_AB)."""
    return np.einsum("nij,njk,nlk->nil", R, cov, R)


def ekf_horizontal(total_std: np.ndarray) -> np.ndarray:
    """(M,) the variance of each horizontal axis given sqrt(P_NN + P_EE) [m or m/s] (M,).

    The trace is kept (P_NN + P_EE = std^2) and shared equally: the log gives the sum only.
    """
    s = np.asarray(total_std, dtype=float)
    return 0.5 * s * s


def accuracy_enu(horizontal_var: np.ndarray, vertical_std: np.ndarray) -> np.ndarray:
    """(M, 3, 3) diag(h, h, v^2): each horizontal axis' variance h (M,), the vertical std (M,)."""
    v = np.asarray(vertical_std, dtype=float)
    h = np.asarray(horizontal_var, dtype=float)
    return diagonal(np.column_stack([h, h, v * v]))


def speed_cov(std: np.ndarray) -> np.ndarray:
    """(M, 3, 3) std^2 I: a receiver's speed accuracy taken as each axis' std [m/s] (M,)."""
    s = np.asarray(std, dtype=float)
    return diagonal(np.column_stack([s * s] * 3))


def full_from_rows(values: np.ndarray, n: int, rows: slice, cols: slice) -> np.ndarray:
    """(M, k, k) a block of (M, n*n) row-major covariances (ROS's ``covariance`` arrays)."""
    m = np.asarray(values, dtype=float).reshape(-1, n, n)
    return m[:, rows, cols]


def resample(t_src: np.ndarray, cov: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 3, 3) covariances at times ``t`` (N,) [s], linear between the log's samples.

    Args:
        t_src: (M,) the samples' times [s], increasing, on the clock of ``t``.
        cov: (M, 3, 3) their covariances.
        t: (N,) the times wanted.

    Each element is interpolated linearly between the two samples around a time (a convex
    combination of two covariances is a covariance); a time outside the samples' span, or whose
    two samples hold a NaN, gets NaN (no extrapolation: the log says nothing there).
    """
    t_src = np.asarray(t_src, dtype=float)
    t = np.asarray(t, dtype=float)
    cov = np.asarray(cov, dtype=float)
    out = np.full((len(t), 3, 3), np.nan)
    if len(t_src) == 0:
        return out
    inside = (t >= t_src[0]) & (t <= t_src[-1])
    if len(t_src) == 1:
        out[t == t_src[0]] = cov[0]
        return out
    k = np.clip(np.searchsorted(t_src, t[inside], side="right") - 1, 0, len(t_src) - 2)
    u = ((t[inside] - t_src[k]) / (t_src[k + 1] - t_src[k]))[:, None, None]
    out[inside] = (1.0 - u) * cov[k] + u * cov[k + 1]
    return out


def kept_times(t: np.ndarray, name: str, source: str) -> tuple[np.ndarray, np.ndarray, str]:
    """(times [s] kept, their indices, a note) of a message's times (M,) [s].

    A time repeated keeps its first sample (an accuracy logged twice at one time: the note
    says how many were left out); a time that is not finite or goes back is refused.

    Raises:
        InputFileError: no sample, a time not finite, or one earlier than the one before it
            (naming the message, the sample and both times).
    """
    t = np.asarray(t, dtype=float)
    if not t.size:
        raise InputFileError(source, f"{name} has no sample")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise InputFileError(source, f"{name} sample {int(bad[0])}: its time is not a number")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        k = int(back[0]) + 1
        raise InputFileError(source, f"{name} sample {k}: its time goes back to {t[k]:.6f} s "
                                     f"after {t[k - 1]:.6f} s; a log's times increase (the log "
                                     "is corrupt): gimbalpin does not reorder them")
    keep = np.flatnonzero(np.concatenate([[True], np.diff(t) > 0]))
    gone = len(t) - len(keep)
    note = f"; {gone} sample(s) repeating the time before left out" if gone else ""
    return t[keep], keep, note
