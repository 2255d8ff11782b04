"""The figure of a tracked flight (matplotlib, optional: ``pip install "gimbalpin[plot]"``)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..plotting import pyplot, save

if TYPE_CHECKING:
    from .track import TrackResult
    from .uncertain_track import TrackUncertainty

__all__ = ["plot_tracking"]

_LABELS = {"angles_only": "angles only (held between commands)",
           "feedforward": "angles + feed-forward rates"}
_COLORS = {"angles_only": "tab:red", "feedforward": "tab:blue"}


#: Most commands' 95 % pixel ellipses drawn in the image panel (evenly chosen).
MAX_DRAWN_ELLIPSES = 40


def plot_tracking(result: TrackResult, path: str | os.PathLike[str], title: str = "",
                  uncertainty: TrackUncertainty | None = None) -> Path:
    """Pixel error of both strategies: over time, its distribution, and the image offsets.

    Panels: (1) the target's distance from the principal point [px] over time, commands marked;
    (2) its empirical distribution with each strategy's 95th percentile; (3) the target's image
    offset (u - cx, v - cy) [px]. Pixels through the rig's lens (``result.intrinsics``).
    Excluded samples (out of reach, singular, behind, outside) are not drawn; their counts are
    in the legend. With a limited gimbal (the rig's
    ``[gimbal.dynamics]``) the lines are its, the ideal gimbal's dotted beside them in (1).
    With the commands' ``uncertainty`` (:mod:`.uncertain_track`): in (1) the band up to the
    95 % pixel ellipse's semi-major at each command (how far the inputs' errors may put the
    target off the principal point), and in (3) the 95 % ellipses of up to
    :data:`MAX_DRAWN_ELLIPSES` commands about their pixels.
    """
    plt = pyplot("the track plot")

    t = result.series.t
    k = result.intrinsics
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    tag = "" if result.limited is None else "limited, "
    for name in ("angles_only", "feedforward"):
        if result.limited is not None:
            ideal = getattr(result, name)
            axes[0].plot(t, np.where(ideal.valid, ideal.pixel_error, np.nan), ":", lw=0.8,
                         color=_COLORS[name], label=f"{_LABELS[name]}, ideal gimbal")
        sim = result.reported(name)
        ok = sim.valid
        stats = sim.stats()
        n_out = int((~ok).sum())
        extra = f", {n_out} excluded" if n_out else ""
        p95 = f"p95 {stats['p95']:.2f} px" if stats else "no valid sample"
        err = np.where(ok, sim.pixel_error, np.nan)  # gaps where excluded
        axes[0].plot(t, err, "-", lw=0.8, color=_COLORS[name],
                     label=f"{_LABELS[name]}: {tag}{p95}{extra}")
        if stats:
            e = np.sort(sim.pixel_error[ok])
            axes[1].plot(e, np.arange(1, len(e) + 1) / len(e), color=_COLORS[name],
                         label=_LABELS[name])
            axes[1].axvline(stats["p95"], color=_COLORS[name], ls="--", lw=1)
        axes[2].plot(sim.pixel[ok, 0] - k.cx, sim.pixel[ok, 1] - k.cy, ".", ms=3,
                     color=_COLORS[name], label=_LABELS[name])
    for tc in result.commands.t:
        axes[0].axvline(tc, color="0.9", lw=0.5, zorder=0)
    if uncertainty is not None:
        _draw_uncertainty(axes, result, uncertainty)
    axes[0].set_xlabel("time [s] (grey: commands)")
    axes[0].set_ylabel("pixel error [px] (distance from the principal point)")
    axes[0].set_title(f"target's image, commands at {result.command_rate:g} Hz")
    axes[0].legend(fontsize=7, loc="upper left", framealpha=0.85)
    axes[0].set_ylim(bottom=0)
    axes[1].set_xlabel("pixel error [px] (dashed: 95th percentile)")
    axes[1].set_ylabel("fraction of samples")
    axes[1].set_title("distribution")
    axes[1].legend(fontsize=8)
    axes[1].grid(alpha=0.3)
    axes[2].set_xlabel("u - cx [px]")
    axes[2].set_ylabel("v - cy [px]")
    axes[2].invert_yaxis()  # image v points down
    axes[2].set_aspect("equal", adjustable="datalim")
    axes[2].set_title("target's image offset" + ("" if k.ideal else f" (through the {k.model} "
                                                                  "lens)"))
    axes[2].legend(fontsize=8)
    axes[2].grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save(fig, path)


def _draw_uncertainty(axes: Any, result: TrackResult, unc: TrackUncertainty) -> None:
    """The 95 % band in panel (1) and ellipses in panel (3) (:func:`plot_tracking`)."""
    from ..uncertainty.ellipse import LEVEL, chi2_2, ellipse_of

    t = result.series.t[unc.index]
    a95 = unc.pixel_ellipses()[0] * np.sqrt(chi2_2(LEVEL))
    if np.isfinite(a95).any():
        axes[0].fill_between(t, 0.0, a95, step="post", color="tab:green", alpha=0.2, lw=0,
                             zorder=0.5,
                             label="95 % pixel ellipse's semi-major at the commands (inputs' "
                                   "errors)")
    k = result.intrinsics
    ok = np.flatnonzero(np.isfinite(unc.pixel_covariance[:, 0, 0]))
    pick = ok[np.unique(np.linspace(0, len(ok) - 1, min(len(ok), MAX_DRAWN_ELLIPSES))
                        .astype(int))] if len(ok) else ok
    for n, i in enumerate(pick):
        ring = ellipse_of(unc.pixel[i] - (k.cx, k.cy), unc.pixel_covariance[i]).polygon(0.95)
        axes[2].plot(ring[:, 0], ring[:, 1], "-", color="tab:green", lw=0.7, alpha=0.7,
                     label="95 % ellipses of the commanded pixel" if n == 0 else None)
