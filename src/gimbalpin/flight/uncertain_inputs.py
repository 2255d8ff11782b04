"""A flight's input errors per sample: a file's blocks, and the log's own where it states them.

``gimbalpin footprint`` and ``gimbalpin track`` take the inputs' errors
(:class:`~gimbalpin.uncertainty.inputs.InputErrors`) from up to three sources: a state file's
``uncertainty`` block, ``--uncertainty FILE`` over it (:func:`gimbalpin.cli.uncertainty.
errors_of`: together "the file's blocks"), and, for a flight log, the errors the log states of
its own estimates at each sample (:func:`gimbalpin.flight.log_errors.log_errors`: position,
velocity, attitude, body rate). :meth:`FlightErrors.at` merges them block by block: **the
log's block wins where both give one** (the log's estimate at that very sample, against a
constant for the whole flight), and the file's blocks fill those the log lacks there (not
logged, or NaN at that time: outside the log's samples). The attitude's tangent space
(``attitude_frame``) is the log's where the log gives the attitude, else the file's.

Times: a log's errors are on the series' samples (:func:`log_errors` with the series, so a PX4
replay's GPS-horizontal samples take the receiver's accuracy); at other times (a footprint
every S seconds, at a photo) they are interpolated linearly between the two samples around,
as :func:`gimbalpin.flight.geotag.states_at` interpolates the states
(:func:`~gimbalpin.flight.log_errors_blocks.resample`: NaN outside the samples).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidInputError
from ..uncertainty.chain import block_size
from ..uncertainty.inputs import InputErrors
from .log_errors import LOG_BLOCKS, LogErrors, log_errors
from .log_errors_blocks import resample

if TYPE_CHECKING:
    from ..model.camera import Intrinsics
    from ..motion.engine import Rig
    from .series import FlightSeries

__all__ = ["FlightErrors", "flight_errors", "log_errors_at"]


@dataclass(frozen=True, eq=False)
class FlightErrors:
    """The input errors of a flight's samples (module docstring).

    Attributes:
        file: the file's blocks (state file, ``--uncertainty``), constant; or None.
        file_source: where they came from, for messages and the outputs.
        log: the log's own errors on the samples' times, or None.
    """

    file: InputErrors | None = None
    file_source: str = ""
    log: LogErrors | None = None

    @property
    def blocks(self) -> tuple[str, ...]:
        """Every block some source gives (somewhere)."""
        given = set(self.file.blocks if self.file is not None else ())
        given |= set(self.log.blocks if self.log is not None else ())
        return tuple(b for b in ("attitude", "position", "velocity", "body_rate", "gimbal",
                                 "gimbal_rate", "intrinsics", "distortion", "target",
                                 "target_velocity", "ground_height", "pixel", "pixel_rate")
                     if b in given)

    def at(self, i: int) -> InputErrors | None:
        """Sample ``i``'s errors (module docstring: the log's blocks win), or None: none there.

        Raises:
            InputFileError: the log's covariance at ``i`` is not one (naming the log, its
                source and the time).
        """
        covs: dict[str, np.ndarray] = {}
        frame = "world"
        if self.file is not None:
            covs.update(self.file.covariances)
            frame = self.file.attitude_frame
        if self.log is not None:
            own = self.log.at(int(i), missing="omit")
            covs.update(own.covariances)
            if "attitude" in own:
                frame = own.attitude_frame
        return InputErrors(covs, frame) if covs else None

    def sources(self) -> dict[str, str]:
        """Block -> where it comes from (the log's, where it gives the block, the file's else)."""
        out = {b: self.file_source for b in (self.file.blocks if self.file else ())}
        if self.log is not None:
            for b in self.log.blocks:
                was = out.get(b)
                out[b] = f"{self.log.path}: {self.log.source[b]}" + (
                    f"; where the log gives none, {was}" if was else "")
        return out

    def check(self, rig: Rig, camera: Intrinsics, needed: tuple[str, ...], option: str) -> None:
        """Refuse errors of the wrong size for the rig and camera, or of no block used.

        Args:
            rig: the rig (the gimbal blocks' size).
            camera: the camera (the intrinsics and distortion blocks' sizes).
            needed: the blocks the results depend on.
            option: the option named where none of ``needed`` is given.

        Raises:
            InvalidInputError: a block of the wrong size (``uncertainty.<block>``), or none of
                ``needed`` given.
        """
        if self.file is not None:
            for b in self.file.blocks:
                self.file.sized(b, block_size(b, rig, camera, self.file))
        if not set(self.blocks) & set(needed):
            raise InvalidInputError(option, "errors of an input the results depend on ("
                                    + ", ".join(needed) + ")",
                                    ", ".join(self.blocks) or "none")


def log_errors_at(log: LogErrors, log_time: Any, series: FlightSeries) -> LogErrors:
    """The log's errors (on ``series``' samples) at times ``log_time`` (K,) on the log's clock.

    Each element linear between the two samples around each time (module docstring), NaN
    outside them; the result's ``t`` is the times from the series' start.
    """
    t = np.asarray(log_time, dtype=float)
    blocks = {b: resample(series.log_time, getattr(log, b), t) for b in LOG_BLOCKS
              if getattr(log, b) is not None}
    return replace(log, t=t - series.t0, **blocks)


def flight_errors(file: InputErrors | None, file_source: str, path: Any = None,
                  series: FlightSeries | None = None, log_time: Any = None,
                  **options: Any) -> FlightErrors | None:
    """The :class:`FlightErrors` of a flight (None: no errors at all).

    Args:
        file: the file's blocks (or None).
        file_source: where they came from.
        path: the flight log whose own errors are read (None: none are).
        series: the flight read from ``path`` (its samples' times and position sources).
        log_time: (K,) times on the log's clock the results are at, or None: the series'
            samples.
        options: :func:`~gimbalpin.flight.log_errors.log_errors`' (``format``,
            ``system_id``, ``instance``, ``topics``, ``msg_dir``: how the log was read).

    Raises:
        InputFileError: the log states no errors gimbalpin reads (or is a states CSV).
    """
    log = None
    if path is not None:
        if series is None:
            raise InvalidInputError("series", "the flight read from the log", "none")
        keep = {k: v for k, v in options.items() if k in ("format", "system_id", "instance",
                                                          "topics", "msg_dir")}
        log = log_errors(path, series, **keep)
        if log_time is not None:
            log = log_errors_at(log, log_time, series)
    if file is None and log is None:
        return None
    return FlightErrors(file, file_source, log)
