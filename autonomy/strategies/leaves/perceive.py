"""Perceiving: taking each conductivity sample once, the detection and contact state, and the
conditions on it."""

from __future__ import annotations

import math
from typing import Any

from py_trees.common import Status

from autonomy.config import SearchParams, StrategyParams
from autonomy.ports import ConductivitySensor, Sample
from autonomy.strategies.leaves.base import Condition, OslBehaviour
from autonomy.strategies.state import NAMESPACE, Contact


class Sensing(OslBehaviour):
    """Takes every conductivity sample that arrived since the last time (the sensor port's
    ``drain``) and, if there is a belief, updates it with each at the position where it arrived (the
    agent's position now, if the sample carries none); the newest is the state's sample. Each sample
    is consumed once, however many Sensing nodes the tree holds. FAILURE when no new sample has come
    for ``sensor_timeout_s`` of mission time (in a search the clock stands still for the tick and the
    readings are taken with it, :class:`autonomy.tick_inputs.TickView`, so a tick that runs long does
    not make the probe look silent)."""

    READS = ("state/started_s",)
    WRITES = ("state/sample", "state/failure")
    PORTS = ("helm", "sensor")

    def __init__(self, params: StrategyParams, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Sensing", namespace=namespace)
        self.timeout_s = params.sensor_timeout_s
        self.belief: Any = None
        self.sensor: ConductivitySensor
        self._shown: Sample | None = None  # the sample the feedback message shows (formatted once)

    def setup(self, **kwargs: Any) -> None:
        super().setup(**kwargs)
        self.belief = kwargs.get("belief")

    def update(self) -> Status:
        now = self.helm.time_s
        last: Sample | None = self.bb.get("state/sample")
        for sample in self.sensor.drain():
            if self.belief is not None:
                x, y = self.helm.position_m() if sample.position_m is None else sample.position_m
                self.belief.update(x, y, sample.concentration_gpm3)
            self.bb.set("state/sample", sample)
            last = sample
        since = last.time_s if last is not None else self.bb.get("state/started_s")
        if now - since > self.timeout_s:
            self.bb.set("state/failure", f"no new conductivity sample for {now - since:.1f} s "
                                         f"(sensor_timeout_s = {self.timeout_s:g})")
            return Status.FAILURE
        if last is None:
            self.feedback_message = "no sample yet"
        elif last is not self._shown:
            self.feedback_message = f"c = {last.concentration_gpm3:.3g} g/m^3"
            self._shown = last
        return Status.SUCCESS


class EvaluatingOdourState(OslBehaviour):
    """Detection state c_t >= tau_d of the newest valid reading, and the contact state the decisions
    use: in contact while the newest detection is less than ``contact_hold_s`` older than the newest
    reading (with a hold of 0, contact is c_t >= tau_d itself). Counts contact onsets and keeps every
    detection in memory. A NaN or infinite reading leaves the state unchanged.

    The hold is what keeps a 2 Hz reading stream from a patchy plume from flipping the Hybrid's
    behaviour on every sample at the plume's fringe: one reading under tau_d between two detections
    is not a loss of contact.

    With a finite ``plume_lost_s``, a valid reading that finds the newest detection at least that old
    un-finds the plume (``state/plume_found`` False), so the tree's Initial Plume Search runs again from
    where the agent is, the belief and the memory of detections kept; the next detection finds it
    again (the decision record shows each loss as a plume-search decision after the first)."""

    READS = ("state/sample", "state/contact", "state/last_detection_s", "state/plume_found")
    WRITES = ("state/evaluated_s", "state/concentration_gpm3", "state/detected", "state/last_detection_s",
              "state/contact", "state/onsets", "state/plume_found", "state/memory")

    def __init__(self, search: SearchParams, *, contact_hold_s: float = 0.0, plume_lost_s: float = math.inf,
                 namespace: str = NAMESPACE) -> None:
        super().__init__("Evaluating Odour State", namespace=namespace)
        if not contact_hold_s >= 0:
            raise ValueError(f"contact_hold_s must be >= 0, got {contact_hold_s!r}")
        if not plume_lost_s > 0:
            raise ValueError(f"plume_lost_s must be > 0 (inf: never lost), got {plume_lost_s!r}")
        self.tau_d = search.tau_d_gpm3
        self.hold_s = contact_hold_s
        self.lost_s = plume_lost_s

    def update(self) -> Status:
        sample: Sample | None = self.bb.get("state/sample")
        if sample is None or sample.time_s <= self.bb.get("state/evaluated_s"):
            return Status.SUCCESS
        self.bb.set("state/evaluated_s", sample.time_s)
        c = sample.concentration_gpm3
        if not math.isfinite(c):
            return Status.SUCCESS
        detected = c >= self.tau_d
        if detected:
            self.bb.get("state/memory").append(Contact(sample.time_s, self.helm.position_m(), c))
            self.bb.set("state/plume_found", True)
            self.bb.set("state/last_detection_s", sample.time_s)
        elif self.bb.get("state/plume_found") and sample.time_s - self.bb.get("state/last_detection_s") >= self.lost_s:
            self.bb.set("state/plume_found", False)
        contact = self.in_contact(sample, detected)
        if contact and not self.bb.get("state/contact"):
            self.bb.set("state/onsets", self.bb.get("state/onsets") + 1)
        self.bb.set("state/detected", detected)
        self.bb.set("state/contact", contact)
        self.bb.set("state/concentration_gpm3", c)
        self.feedback_message = "detecting" if detected else ("in contact" if contact else "no detection")
        return Status.SUCCESS

    def in_contact(self, sample: Sample, detected: bool) -> bool:
        """The contact state after a valid reading: a detection, or one within the hold."""
        return detected or sample.time_s - self.bb.get("state/last_detection_s") < self.hold_s


class PlumeNotFound(Condition):
    """No reading has reached tau_d yet, or the plume was lost since (EvaluatingOdourState's ``plume_lost_s``)."""

    READS = ("state/plume_found",)

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Plume Not Found?", namespace=namespace)

    def check(self) -> bool:
        return not self.bb.get("state/plume_found")


class OdourDetected(Condition):
    """In contact with the plume (c_t >= tau_d, held for ``contact_hold_s``; see EvaluatingOdourState)."""

    READS = ("state/contact",)

    def __init__(self, *, namespace: str = NAMESPACE) -> None:
        super().__init__("Odour Detected?", namespace=namespace)

    def check(self) -> bool:
        return bool(self.bb.get("state/contact"))
