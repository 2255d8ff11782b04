"""Plots of a replayed flight (matplotlib, optional: ``pip install "gimbalpin[plot]"``).

Drawn and saved as every figure is (:mod:`gimbalpin.plotting`): in the format the path's name
says, to exactly the path given (never with a suffix appended).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..plotting import plot_format, pyplot, save

if TYPE_CHECKING:
    from ..motion.optics import Intrinsics
    from .replay import FlightSeries

__all__ = ["plot_track"]


def plot_track(series: FlightSeries, results: dict[str, np.ndarray], intrinsics: Intrinsics,
               path: str | os.PathLike[str]) -> Path:
    """One figure of a replay, labelled axes and units.

    Panels: the point's camera-frame velocity, its pixel track on the image rectangle, and the
    gimbal and stabilizer angles over time.
    """
    fmt = plot_format(path)
    plt = pyplot("a plot")

    t = series.t
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    for name in ("x", "y", "z"):
        ax.plot(t, results[f"point_velocity_camera_{name}"], label=f"C_pdot_i {name}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("point velocity in C [m/s]")
    ax.set_title("the point's velocity relative to the camera")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1]
    inside = ~results["image_outside_image"].astype(bool)
    ax.plot([0, intrinsics.width, intrinsics.width, 0, 0],
            [0, 0, intrinsics.height, intrinsics.height, 0], "k-", lw=1)
    sc = ax.scatter(results["image_pixel_u"][inside], results["image_pixel_v"][inside],
                    c=t[inside], s=4, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="time [s]")
    ax.set_xlim(-0.05 * intrinsics.width, 1.05 * intrinsics.width)
    ax.set_ylim(1.05 * intrinsics.height, -0.05 * intrinsics.height)  # image v points down
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(f"pixel track ({int(inside.sum())} of {len(t)} samples in view)")
    ax = axes[2]
    deg = np.degrees
    ax.plot(t, deg(series.states.gimbal_yaw), label="gimbal yaw")
    ax.plot(t, deg(series.states.gimbal_pitch), label="gimbal pitch")
    head = "head_yaw" in results  # a 3-axis head: its joints, no stabilizer
    for key, label in ((("head_yaw", "head yaw joint"), ("head_roll", "head roll joint"),
                        ("head_pitch", "head pitch joint")) if head else
                       (("stabilizer_roll", "stabilizer roll joint"),
                        ("stabilizer_pitch", "stabilizer pitch joint"))):
        ax.plot(t, deg(results[key]), label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("angle [deg]")
    ax.set_title("gimbal and head joints" if head else "gimbal and stabilizer")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, path, fmt=fmt)
