"""The look-ahead switch of the path-following guidances (ours; docs/AVOIDANCE.md "Paths with turns").

One definition, shared by the vector-field guidance (``vf-smc``) and the LOS guidance with the
paper's avoidance (``los-smc-vo``), so a comparison of the two on paths with turns differs in the
guidance law alone. Within H (the reach horizon of the obstacle field) of the end of segment k,
the next leg is tested by the reach rule (:meth:`ObstacleField.reaches_ahead`): the leg itself
from its waypoint, and the course the guidance would choose on it (its own law for segment
k + 1 at the ship's position). If either enters, within H, the ConfP of an obstacle beyond the
waypoint that the present course does not, the tracker moves to segment k + 1 now: the ship
takes up the next leg early and the reach rule acts on it while the turn can still be made.

The test is pure (no latch or side state): where it does not fire, and always on single-leg
paths, the trajectory is bitwise the one without it.
"""
from __future__ import annotations


class PathLookahead:
    """Mixin for a guidance with ``tracker`` (a :class:`~shipgnc.core.path.PathTracker`), ``field``
    (an :class:`~shipgnc.controllers.obstacle_field.ObstacleField`) and :meth:`course_on`."""

    def course_on(self, gamma_p: float, y_e: float, y_int: float = 0.0) -> float:
        """The guidance's course (rad, before the repelling field and drift compensation) on a
        segment of path angle ``gamma_p`` at cross-track error ``y_e`` (m); ``y_int`` is an
        integral state (m) where the law has one."""
        raise NotImplementedError

    def _lookahead_switch(self, t, obs, y_e, gamma_p, k, y_int: float = 0.0):
        """(y_e, gamma_p, k) after the look-ahead switch (the ``path_lookahead`` parameter).

        ``y_int`` is the present segment's integral state (the LOS law's; 0 on a new leg). See
        the module docstring.
        """
        path = self.tracker.path
        if k >= path.n_segments - 1:
            return y_e, gamma_p, k
        _, s, _ = path.cross_track(obs.x, obs.y, k)
        if not path.segment(k)[3] - s < self.field.horizon_m:
            return y_e, gamma_p, k
        ye_n, _, gamma_n = path.cross_track(obs.x, obs.y, k + 1)
        chi_now = self.course_on(gamma_p, y_e, y_int)
        chi_next = self.course_on(gamma_n, ye_n)
        x1, y1, _, _, c1, s1 = path._segments[k + 1]
        if not self.field.reaches_ahead(obs.x, obs.y, chi_now, chi_next, obs.U, t, (x1, y1, c1, s1)):
            return y_e, gamma_p, k
        self.tracker.k = k + 1
        return ye_n, gamma_n, k + 1
