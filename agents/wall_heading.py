"""Heading from walls that meet at right angles, when the scans show that they do.

Scan-to-map matching corrects the pose against the map drawn so far, and that map was drawn
at the corrected poses: a heading error made where few walls were in reach is drawn into
the map, later scans agree with it, and the error stays. With 24 sonars of 15 cm range the
matcher sees a few centimetres of wall at a time, so such errors build up: measured before
this module, the own heading drifted 10-15 degrees in 300 s of exploring the office, and
the own map's occupied F1 fell to 0.48.

Most indoor worlds have an absolute reference the map itself does not carry: their walls
run in two perpendicular directions (the "Manhattan world" of Coughlan and Yuille, ICCV
1999, a prior many indoor SLAM systems use). Each pair of echo points of neighbouring beams
close together lies on one wall; its direction in the world frame is the robot's heading
plus its direction in the robot frame, so the difference between that direction and the
nearest of the walls' directions is a measurement of the heading error, independent of how
the map was drawn.

:class:`WallHeading` first *learns* whether the world is such a one: over its first
``learn_segments`` pieces of wall (the first seconds) it takes the mean of four times each
direction as a unit vector; its length (the resultant length) is near 1 when the directions
cluster at one angle modulo 90 degrees and near 0 when they spread (a world of curved or
oblique walls). Meanwhile it estimates the walls' direction, from the first scan on (at the
known start pose the heading is exact), as a Kalman filter would: scans taken while the
heading is sure move it most. Above ``min_concentration`` it goes on to measure: the pieces
of wall within ``gate`` of the walls' directions (not corners, curved obstacles, oblique
walls) give the heading error as their median, with variance ``sigma**2 / n`` plus the
direction's, which the pose filter fuses like any other measurement. A resultant that is
neither clearly high nor clearly low (from ``defer_concentration`` to ``min_concentration``)
puts the decision off until ``defer_segments`` pieces have shown more of the world: on real
maps drawn at an angle to their pixels the walls are stepped and their pieces spread, while
over more walls a curved or oblique world's resultant falls.

Measured with the value-iteration explorer over 300 simulated s
(``scripts/eval_localization.py``, default odometry): over 20 runs on the maze, the office
and three 1.5 m procedural layouts the own map's mean occupied F1 rose from 0.686 to 0.973
and the mean position error at the end fell from 6.6 to 1.3 cm; on 48 runs of other
layouts and seeds, from 0.77 to 0.93 and from 4.6 to 1.8 cm (docs/localization.md,
"Heading from walls that meet at right angles").

Everything here uses only what a robot has: its echoes and its heading estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["WallHeading", "WallHeadingConfig"]

QUARTER_TURN = 0.5 * math.pi


@dataclass(frozen=True)
class WallHeadingConfig:
    """Settings of :class:`WallHeading`.

    Attributes:
        enabled: Learn and use the walls' directions (False: never measure the heading).
        sigma: Standard deviation of one wall piece's direction (rad): two echo points
            2-4 cm apart with 2 mm range noise give about 6 degrees.
        gate: Pieces farther than this from the walls' directions are left out (rad):
            corners, curved obstacles, oblique walls and large errors.
        min_pieces: Least pieces of wall in a scan, within the gate, for a measurement.
        learn_segments: Pieces of wall seen before deciding whether the walls are
            rectilinear (a few seconds of exploring); until then the walls' direction is
            learnt and the heading left alone.
        min_concentration: Least resultant length of the pieces' directions times four
            (0: spread evenly, 1: all at one angle modulo 90 degrees) for the walls to
            count as rectilinear after ``learn_segments`` pieces.
        defer_concentration: A resultant length from this up to ``min_concentration``
            after ``learn_segments`` pieces puts the decision off until ``defer_segments``
            pieces are in, when it is taken against this lower bar. The first seconds show
            one or two walls of any world, and a map drawn at an angle to its pixels has
            stepped walls whose pieces spread; over more walls a rectilinear world's
            resultant rises and a curved or oblique one's falls. Equal to
            ``min_concentration``: decide once, after ``learn_segments`` pieces.
        defer_segments: Pieces of wall after which a decision put off is taken (at least
            ``learn_segments``).
    """

    enabled: bool = True
    sigma: float = math.radians(6.0)
    gate: float = math.radians(8.0)
    min_pieces: int = 2
    learn_segments: int = 300
    min_concentration: float = 0.6
    defer_concentration: float = 0.45
    defer_segments: int = 1000

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ValueError(f"enabled must be true or false, got {self.enabled!r}")
        if not (math.isfinite(self.sigma) and self.sigma > 0):
            raise ValueError(f"sigma must be a finite angle > 0 (rad), got {self.sigma}")
        if not 0 < self.gate < 0.25 * math.pi:
            raise ValueError(f"gate must be in (0, pi/4) rad, got {self.gate}")
        if self.min_pieces < 1 or self.learn_segments < 1:
            raise ValueError("min_pieces and learn_segments must be >= 1")
        if not 0 <= self.min_concentration <= 1:
            raise ValueError(f"min_concentration must be in [0, 1], got {self.min_concentration}")
        if not 0 <= self.defer_concentration <= self.min_concentration:
            raise ValueError(
                "defer_concentration must be in [0, min_concentration = "
                f"{self.min_concentration}], got {self.defer_concentration}"
            )
        if self.defer_segments < self.learn_segments:
            raise ValueError(
                f"defer_segments must be >= learn_segments = {self.learn_segments}, "
                f"got {self.defer_segments}"
            )


def _median(values: np.ndarray) -> float:
    """``np.median`` of a short 1-D array, the same number, without its overhead (about 9
    of the 21 us a measurement took): the middle value, or the mean of the two."""
    ordered = np.sort(values)
    half = ordered.size // 2
    if ordered.size % 2:
        return float(ordered[half])
    return float((ordered[half - 1] + ordered[half]) / 2)


class WallHeading:
    """Learns whether the walls are rectilinear and their direction; measures the heading.

    The walls' direction ``psi`` (modulo 90 degrees) is estimated as the heading is: with a
    variance, from the first scan that shows pieces of wall on (at the known start pose,
    or soon after, while the heading is sure). A scan's pieces of wall within the gate
    give ``m``, their median difference from ``psi`` at the current heading estimate, an
    observation of ``theta - psi`` with variance ``sigma**2 / n``. Both unknowns share its
    innovation in proportion to their variances (``P`` the heading's, from the pose filter,
    ``Q`` the direction's): the heading is corrected by ``-P / S * m`` and the direction by
    ``Q / S * m`` (``S = P + Q + sigma**2 / n``), so scans taken while the heading is sure
    fix the direction and scans taken after a drift correct the heading. (The correlation
    the shared innovation leaves between the two is not kept.) The heading is corrected only
    once the first ``learn_segments`` pieces have shown the walls to be rectilinear (the
    resultant length of four times their directions at least ``min_concentration``; a
    resultant from ``defer_concentration`` up puts the decision off until
    ``defer_segments`` pieces, when that lower bar holds); until then only ``psi`` is
    learnt, and if they are not, nothing more is done.

    Args:
        config: Settings.

    Attributes:
        direction: The walls' direction modulo 90 degrees (rad, in about [-pi/4, pi/4)),
            once a scan has shown walls; ``None`` before, or if they are not rectilinear.
        direction_var: Its variance (rad^2; infinite before).
        concentration: The resultant length the decision was taken on (``None`` before,
            and while it is put off).
        measurements: Heading measurements made so far.
    """

    def __init__(self, config: WallHeadingConfig | None = None) -> None:
        self.config = config or WallHeadingConfig()
        self.reset()

    def reset(self) -> None:
        """Forget what was learnt (a new episode)."""
        self.direction: float | None = None
        self.direction_var = math.inf
        self.concentration: float | None = None
        self.measurements = 0
        self._resultant = np.zeros(2)
        self._seen = 0

    @property
    def decided(self) -> bool:
        """Whether the learning phase is over."""
        return self.concentration is not None

    @property
    def rectilinear(self) -> bool:
        """Whether the walls were found to meet at right angles (False while learning)."""
        return self.decided and self.direction is not None

    def measure(
        self, heading: float, heading_var: float, pieces: np.ndarray
    ) -> tuple[float, float] | None:
        """The heading error the wall pieces show, with its variance, or None.

        Args:
            heading: The current heading estimate (rad).
            heading_var: Its variance (rad^2).
            pieces: Robot-frame vectors ``(n, 2)`` along pieces of wall (from one echo point
                to the next beam's).

        Returns:
            ``(error, variance)``: the estimate minus the heading the walls give (rad) and
            the variance to fuse it with (rad^2: the pieces' and the direction's); None
            while learning, where the walls are not rectilinear, or with too few pieces
            within the gate. The direction is updated with the same innovation.
        """
        cfg = self.config
        if not cfg.enabled or len(pieces) == 0 or (self.decided and self.direction is None):
            return None
        angles = heading + np.arctan2(pieces[:, 1], pieces[:, 0])
        # Past the return above, no direction yet means no decision yet either.
        if not self.decided:  # the 4x directions' resultant
            four = 4 * angles
            quad = (float(np.cos(four).sum()), float(np.sin(four).sum()))
            self._resultant[0] += quad[0]
            self._resultant[1] += quad[1]
            self._seen += len(angles)
        if self.direction is None:
            if len(angles) >= cfg.min_pieces:  # the first direction: this scan's
                rough = 0.25 * math.atan2(quad[1], quad[0])
                off = self._near_axes(angles, rough)
                if off.size >= cfg.min_pieces:
                    self.direction = rough + _median(off)
                    self.direction_var = heading_var + cfg.sigma**2 / off.size
            self._decide()
            return None
        off = self._near_axes(angles, self.direction)
        rectilinear = self._decide()
        if off.size < cfg.min_pieces or self.direction is None:
            return None
        error, noise = _median(off), cfg.sigma**2 / off.size
        total = heading_var + self.direction_var + noise
        self.direction += self.direction_var / total * error
        self.direction_var -= self.direction_var**2 / total
        if not rectilinear:  # learning: the direction alone takes the innovation
            return None
        self.measurements += 1
        return error, self.direction_var + noise

    def _decide(self) -> bool:
        """Take the decision once enough pieces are in; whether the walls are rectilinear.

        After ``learn_segments`` pieces a resultant length of ``min_concentration`` or more
        passes and one below ``defer_concentration`` fails; one between puts the decision
        off (nothing measured yet, the direction still learnt) until ``defer_segments``
        pieces, when ``defer_concentration`` is the bar.
        """
        cfg = self.config
        if self.decided or self._seen < cfg.learn_segments:
            return self.rectilinear
        resultant = float(np.hypot(*self._resultant) / self._seen)
        bar = cfg.min_concentration
        if self._seen >= cfg.defer_segments:
            bar = cfg.defer_concentration
        elif cfg.defer_concentration <= resultant < bar:
            return False  # put off
        self.concentration = resultant
        if resultant < bar:
            self.direction = None
        return self.rectilinear

    def _near_axes(self, angles: np.ndarray, direction: float) -> np.ndarray:
        """The angles' differences from the nearest of ``direction + k * 90 deg`` (rad),
        those within the gate only."""
        off = np.mod(angles - direction + 0.5 * QUARTER_TURN, QUARTER_TURN) - 0.5 * QUARTER_TURN
        return off[np.abs(off) < self.config.gate]
