"""The plant with a schedule: the true load changes at given times (``load=KG@T``), and a wall
is there only in its window (``wall=DEG:KE@START+DURATION``).

Time is counted in integrated steps (ns since the plant's t = 0), not read from a clock, so
``sim`` and the emulator see the same jump at the same step.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace

from sea_hil.model.sea import SeaModel, SeaParams, SeaState


class ScheduledSeaModel(SeaModel):
    """A :class:`SeaModel` whose load becomes ``load_kg`` at each ``(t_ns, load_kg)`` change.

    Before the first change it is the plain model; at a change the dynamics switch to a model
    with the new load (gravity and link inertia jump), from the same state. ``wall_window``
    (start_ns, end_ns or None) has the wall present only from start to end; it switches at
    the first step at or after each time.
    """

    def __init__(
        self,
        params: SeaParams,
        period_s: float,
        substeps: int,
        loads: Iterable[tuple[int, float]],
        wall_window: tuple[int, int | None] | None = None,
    ) -> None:
        super().__init__(params, period_s, substeps)
        self._wall_window = wall_window
        self._changes = sorted(loads)  # (t_ns, load_kg)
        self._t_ns = 0
        self._period_ns = round(period_s * 1e9)
        self._initial: SeaState | None = None
        self._active: SeaModel | None = None

    def reset(self, state: SeaState) -> None:
        super().reset(state)
        self._initial = state
        self._active = None
        self._t_ns = 0
        self.wall_present = self._wall_on(0)

    def _wall_on(self, t_ns: int) -> bool:
        window = self._wall_window
        if window is None:
            return True
        start, end = window
        return start <= t_ns and (end is None or t_ns < end)

    def step(self, current_cmd_permille: float, duration_s: float | None = None) -> SeaState:
        while self._changes and self._t_ns >= self._changes[0][0]:
            _, load = self._changes.pop(0)
            nxt = SeaModel(replace(self.params, load_kg=load), self.period_s, self.substeps)
            nxt.reset(self._initial if self._initial is not None else self.state)
            self._active = nxt
        self.wall_present = self._wall_on(self._t_ns)
        dt_ns = self._period_ns if duration_s is None else max(0, round(duration_s * 1e9))
        self._t_ns += dt_ns
        model = self._active
        if model is not None:
            model.wall_present = self.wall_present
        if model is None:
            return super().step(current_cmd_permille, duration_s)
        model.state = self.state
        model.external_torque_nm = self.external_torque_nm
        self.state = model.step(current_cmd_permille, duration_s)
        return self.state

    @property
    def load_kg(self) -> float:
        """The true load now, kg."""
        return (self._active or self).params.load_kg
