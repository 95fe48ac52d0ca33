"""The boat app's pacing on the autopilot's clock, and what it does when the link goes quiet.

:class:`LinkWatch` is the search runner's ``wait`` for a MAVLink boat: it returns once the mission
clock (the autopilot's, ``MavsdkVehicle.time_s``) reaches the next tick. When the autopilot has not
been heard for ``LINK_QUIET_S`` of mission time the search pauses: the tree is not ticked, no command
is sent, the autopilot holds the boat as PX4 does on its own (its data-link loss failsafe,
``COM_DL_LOSS_T`` / ``NAV_DLL_ACT``), and the probe's readings keep being queued (its link is not
MAVLink's). The same pause holds while the autopilot is heard but reports no position (GPS lost).
One line says the link went quiet, one that it is back (with the outage's length); a
goto or hold that timed out is sent again, and the search resumes. It gives up with ``LOST_LINK``
once the silence reaches ``link_loss_s``.

How the silence is measured: on the mission clock, as the wall time since the autopilot was last
heard times the rate its clock was measured to run against the wall clock before the outage
(``MavsdkVehicle.silence_s``; 10 in a 10x SITL, 1 on the boat). So ``--link-loss-s 20`` means 20 s of
the autopilot's time, at any SITL speed, the same unit as the caps and ``COM_DL_LOSS_T``. The
probe's stream would be another clock, but a silent probe must not read as a lost link, nor a lost
link wait on a probe that may be silent too.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field

from autonomy.search import Outcome

LINK_QUIET_S = 2.0  # mission seconds without the autopilot's clock: the link is quiet, the search pauses
DEFAULT_LINK_LOSS_S = 20.0  # mission seconds of silence after which the mission ends as lost_link


@dataclass
class Outage:
    start_s: float  # mission clock (the vehicle's), when the autopilot was last heard
    duration_s: float | None = None  # None while it lasts, or if the mission gave up in it


@dataclass
class LinkWatch:
    """``wait(until_s)`` for :func:`autonomy.search.run_search` on a MAVLink vehicle (see the module)."""

    vehicle: object  # MavsdkVehicle: time_s, silence_s, pending, resend_pending()
    stop: threading.Event
    link_loss_s: float = DEFAULT_LINK_LOSS_S
    say: Callable[[str], None] = print
    outages: list[Outage] = field(default_factory=list)
    lost_position: bool = False
    position_losses: int = 0
    _position_lost_s: float = 0.0
    reason: str = ""  # why it gave up

    def __post_init__(self) -> None:
        if not self.link_loss_s > LINK_QUIET_S:
            raise ValueError(f"link_loss_s must be > {LINK_QUIET_S:g} s (the quiet threshold), "
                             f"got {self.link_loss_s!r}")

    @property
    def quiet(self) -> bool:
        return bool(self.outages) and self.outages[-1].duration_s is None

    def __call__(self, until_s: float) -> Outcome | None:
        v = self.vehicle
        while True:
            if self.stop.is_set():
                return Outcome.STOPPED
            silence_s = v.silence_s
            if silence_s > LINK_QUIET_S:
                if not self.quiet:
                    self.outages.append(Outage(v.time_s - silence_s))
                    self.say(f"link quiet: autopilot not heard for {silence_s:.1f} s; search paused, the autopilot "
                             f"holds on its own failsafe; giving up after {self.link_loss_s:g} s")
                if silence_s >= self.link_loss_s:
                    self.reason = (f"the autopilot was not heard for {silence_s:.1f} s "
                                   f"(--link-loss-s {self.link_loss_s:g})")
                    self.say(f"link lost: {self.reason}")
                    return Outcome.LOST_LINK
            elif (age_s := v.position_age_s) > LINK_QUIET_S:  # the autopilot is heard, without a position
                if not self.lost_position:
                    self.lost_position = True
                    self.position_losses += 1
                    self.say(f"no position from the autopilot for {age_s:.1f} s (GPS lost?); search paused")
                if age_s >= self.link_loss_s:
                    self.reason = (f"no position from the autopilot for {age_s:.1f} s "
                                   f"(--link-loss-s {self.link_loss_s:g})")
                    self.say(f"giving up: {self.reason}")
                    return Outcome.LOST_LINK
                self._position_lost_s = age_s
            elif self.quiet or self.lost_position:
                if self.lost_position:
                    self.lost_position = False
                    self.say(f"position back after about {self._position_lost_s:.1f} s; search resumes")
                    v.resend_pending()
                    continue
                outage = self.outages[-1]
                outage.duration_s = v.time_s - outage.start_s
                self.say(f"link back after {outage.duration_s:.1f} s of silence; search resumes")
                v.resend_pending()
                continue
            elif v.time_s >= until_s:
                if v.pending is not None:
                    v.resend_pending()
                return None
            self.stop.wait(0.01)

    def summary(self) -> dict:
        """For the measures: the outages ridden out (mission seconds)."""
        done = [o.duration_s for o in self.outages if o.duration_s is not None]
        return {"link_outages": len(self.outages), "link_outages_resumed": len(done),
                "link_outage_s": [round(d, 2) for d in done], "link_loss_s": self.link_loss_s,
                "position_losses": self.position_losses}
