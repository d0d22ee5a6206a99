"""The sample schedule of a run: when each cycle samples, and whether it sends a SYNC.

Nominal: cycle k samples at k·T and sends its SYNC. The timing faults of the spec
(``sea_hil.injection``, side ``timing``) change that, deterministically from one seed:

- ``jitter``: t_k = k·T + e_k, e_k drawn per cycle (clipped to ±0.45·T so samples stay in
  order; e_0 = 0, cycle 0 is the plant's t = 0), or e_k replayed from a recorded run's
  wake-up errors (cyclically);
- ``stall``: cycles whose nominal time falls in a stall send nothing (no SYNC, no RPDO, no
  heartbeat) and run as stale cycles the controller skipped itself (``sample_owed`` False:
  not stale feedback, as after a real-time stall);
- ``syncloss``: the cycle sends no SYNC (its RPDO still goes): a stale cycle.

``sim`` and both lockstep nodes walk the same schedule forwards (``cycle``), so the
controller's sample times and the plant's step (the interval between two SYNCs) agree.
Draws per cycle, in this order: jitter, stall rate, SYNC loss, each only while its item acts.
"""

from __future__ import annotations

import enum
import random
from collections.abc import Sequence

from sea_hil.injection import Injection, InjectionPlan, Jitter, Side

JITTER_CLIP = 0.45  # |e_k| ≤ 0.45·T


class Slot(enum.Enum):
    """What a cycle does on the bus."""

    NORMAL = "normal"  # SYNC, sample, RPDO
    NO_SYNC = "no sync"  # a lost SYNC: no sample; the RPDO goes
    STALLED = "stalled"  # the controller stalls: nothing sent, no sample owed


class SampleSchedule:
    """Sample times and slots of the cycles of one run; walked forwards only."""

    def __init__(
        self,
        period_ns: int,
        plan: InjectionPlan,
        seed: int,
        replay_errors_ns: Sequence[int] = (),
    ) -> None:
        self.period_ns = period_ns
        self.plan = plan
        items = plan.of(Side.TIMING)
        self._jitter = [f for f in items if f.name == "jitter"]
        self._stalls = [f for f in items if f.name == "stall"]
        self._losses = [f for f in items if f.name == "syncloss"]
        self.nominal = not items
        self._rng = random.Random(plan.seed_for(Side.TIMING, seed))
        recorded = [e for j in self.replays for e in j.errors_ns]
        self._replay = recorded or list(replay_errors_ns)
        self._k = -1
        self._t = 0
        self._slot = Slot.NORMAL
        self._stall_until_ns = -1  # nominal time before which cycles are stalled

    @property
    def replays(self) -> tuple[Jitter, ...]:
        """The ``jitter=replay:`` values of the plan (their errors are read by the CLI,
        ``sea_hil.record.timing_replay``)."""
        out = []
        for f in self._jitter:
            if isinstance(f.value, Jitter) and f.value.distribution == "replay":
                out.append(f.value)
        return tuple(out)

    @property
    def replay_ready(self) -> bool:
        """Whether a ``jitter=replay:`` has its recorded errors (True without a replay)."""
        return not self.replays or bool(self._replay)

    def cycle(self, k: int) -> tuple[int, Slot]:
        """(sample time ns since the run's start, slot) of cycle k (k never goes back)."""
        if k < self._k:
            raise ValueError(f"the sample schedule walks forwards: cycle {k} after {self._k}")
        while self._k < k:
            self._k += 1
            self._t, self._slot = self._draw(self._k)
        return self._t, self._slot

    def _draw(self, k: int) -> tuple[int, Slot]:
        nominal = k * self.period_ns
        if self.nominal or k == 0:
            return nominal, Slot.NORMAL
        t = nominal + self._error_ns(k, nominal)
        slot = Slot.NORMAL
        for f in self._stalls:
            if not f.active(nominal) or not isinstance(f.value, tuple):
                continue
            ms, p = f.value
            start = self._stall_start(f, nominal, p)
            if start:
                self._stall_until_ns = max(self._stall_until_ns, nominal + round(ms * 1e6))
        if nominal < self._stall_until_ns:
            slot = Slot.STALLED
        for f in self._losses:
            if f.active(nominal) and self._rng.random() < f.number and slot is Slot.NORMAL:
                slot = Slot.NO_SYNC
        return t, slot

    def _stall_start(self, f: Injection, nominal_ns: int, p: float) -> bool:
        if p > 0.0:
            return self._rng.random() < p
        start = round((f.start_s or 0.0) * 1e9)
        return start <= nominal_ns < start + self.period_ns

    def _error_ns(self, k: int, nominal_ns: int) -> int:
        clip = JITTER_CLIP * self.period_ns
        e = 0.0
        for f in self._jitter:
            j = f.value
            if not isinstance(j, Jitter) or not f.active(nominal_ns):
                continue
            if j.distribution == "normal":
                e += self._rng.gauss(0.0, j.amount_us * 1e3)
            elif j.distribution == "uniform":
                e += self._rng.uniform(-j.amount_us * 1e3, j.amount_us * 1e3)
            elif self._replay:
                e += self._replay[(k - 1) % len(self._replay)]
        return round(max(-clip, min(clip, e)))

    def sync_times(self) -> SyncTimes:
        """The sample times of the SYNCs, in order (the plant's steps)."""
        return SyncTimes(self)


class SyncTimes:
    """The n-th SYNC's sample time of a schedule (n = 0: the plant's t = 0), walked forwards."""

    def __init__(self, schedule: SampleSchedule) -> None:
        self._s = schedule
        self._k = 0

    def next_ns(self) -> int:
        """The sample time of the next SYNC after the last one returned (the first: 0)."""
        while True:
            t, slot = self._s.cycle(self._k)
            self._k += 1
            if slot is Slot.NORMAL:
                return t
