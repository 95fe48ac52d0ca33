"""The MAVLink mission protocol, vehicle side: uploads, downloads, clearing, and progress.

Uploads (``MISSION_COUNT`` -> we request each item with ``MISSION_REQUEST_INT`` -> ``MISSION_ACK``)
are retried on the wall clock (``RETRY_S``, ``RETRIES``) and handed whole to the autopilot;
downloads return the items exactly as uploaded (int or float style). Missions (type 0),
fences (1) and rally points (2) are kept apart. Progress goes out as ``MISSION_CURRENT`` (on
change and streamed) and ``MISSION_ITEM_REACHED``, in the seq numbers of the uploaded items.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as ml

from sitl.mavlink.mission_items import MAX_ITEMS, MissionError, RawItem, to_fence, to_mission
from sitl.vehicle_types import Ack, Event, FenceCircle, Mode, Status

if TYPE_CHECKING:
    from sitl.mavlink.frontend import Px4Frontend
    from sitl.mavlink.link import Link

RETRY_S = 0.5
RETRIES = 5


@dataclass
class Upload:
    """An upload in progress: the vehicle requests items one by one."""

    link: Link
    partner: tuple[int, int]
    mission_type: int
    count: int
    items: list[RawItem]
    last_request_wall_s: float
    retries: int = 0

    @property
    def next_seq(self) -> int:
        return len(self.items)


class MissionTransfer:
    def __init__(self, fe: Px4Frontend) -> None:
        self.fe = fe
        self._uploads: dict[int, Upload] = {}
        self._stored: dict[int, list[RawItem]] = {0: [], 1: [], 2: []}
        self._waypoint_seqs: list[int] = []
        self._last_reached_seq = -1
        self._started = False
        self._last_current: tuple[int, int, int, int] | None = None

    def handlers(self) -> dict[str, Callable]:
        return {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request_int,
            "MISSION_REQUEST": self._on_request,
            "MISSION_CLEAR_ALL": self._on_clear_all,
            "MISSION_SET_CURRENT": self._on_set_current,
            "MISSION_ACK": self._on_ack,
        }

    # ----------------------------------------------------------------- upload

    def _ack(self, link: Link, target: tuple[int, int], mission_type: int, code: int) -> None:
        self.fe.send(link, ml.MAVLink_mission_ack_message(target[0], target[1], code, mission_type))

    def _on_count(self, link: Link, msg, source) -> None:
        mtype = msg.mission_type
        if mtype not in self._stored:
            self._ack(link, source, mtype, ml.MAV_MISSION_UNSUPPORTED)
            return
        if msg.count > MAX_ITEMS:
            self._ack(link, source, mtype, ml.MAV_MISSION_NO_SPACE)
            return
        if msg.count == 0:
            self._ack(link, source, mtype, self._commit(mtype, []))
            return
        self._uploads[mtype] = Upload(link, source, mtype, msg.count, [], self.fe.wall())
        self._request_item(self._uploads[mtype])

    def _request_item(self, up: Upload) -> None:
        up.last_request_wall_s = self.fe.wall()
        self.fe.send(up.link, ml.MAVLink_mission_request_int_message(up.partner[0], up.partner[1], up.next_seq,
                                                                       up.mission_type))

    def _on_item(self, link: Link, msg, source) -> None:
        up = self._uploads.get(msg.mission_type)
        if up is None or up.link is not link:
            stored = self._stored.get(msg.mission_type)
            if stored and msg.seq == stored[-1].seq:  # our ACK was lost: say it again
                self._ack(link, source, msg.mission_type, ml.MAV_MISSION_ACCEPTED)
            return
        if msg.seq != up.next_seq:
            self._request_item(up)
            return
        try:
            up.items.append(RawItem.from_message(msg))
        except (ValueError, OverflowError):
            del self._uploads[msg.mission_type]
            self._ack(link, source, msg.mission_type, ml.MAV_MISSION_INVALID)
            return
        up.retries = 0
        if up.next_seq < up.count:
            self._request_item(up)
            return
        del self._uploads[msg.mission_type]
        self._ack(link, source, msg.mission_type, self._commit(msg.mission_type, up.items))

    def _commit(self, mission_type: int, items: list[RawItem]) -> int:
        """Hand a complete upload to the autopilot; the MAV_MISSION_RESULT."""
        ap = self.fe.ap
        try:
            if mission_type == ml.MAV_MISSION_TYPE_MISSION:
                plan = to_mission(items, self.fe.frame)
                ack = ap.upload_mission(plan.waypoints) if items else self._clear(mission_type)
                if ack.ok:
                    self._waypoint_seqs = plan.waypoint_seqs
                    self._last_reached_seq = -1
                    self._started = False
            elif mission_type == ml.MAV_MISSION_TYPE_FENCE:
                circles = to_fence(items, self.fe.frame)
                ack = ap.upload_fence(circles) if items else self._clear(mission_type)
            else:
                ack = Ack.accepted()
        except MissionError as exc:
            self.fe.statustext(str(exc), ml.MAV_SEVERITY_WARNING)
            return exc.code
        if not ack.ok:
            self.fe.statustext(ack.reason, ml.MAV_SEVERITY_WARNING)
            return ml.MAV_MISSION_DENIED if ack.result == "denied" else ml.MAV_MISSION_ERROR
        self._stored[mission_type] = items
        self._last_current = None
        return ml.MAV_MISSION_ACCEPTED

    def preload_fence(self, circles: list[FenceCircle]) -> None:
        """A fence that is on the vehicle from the start (downloadable like an uploaded one)."""
        items = []
        for seq, c in enumerate(circles):
            lat, lon, _ = self.fe.frame.to_e7(c.x_m, c.y_m)
            items.append(RawItem(seq, ml.MAV_FRAME_GLOBAL_INT, ml.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 0, 1,
                                 c.radius_m, 0.0, 0.0, 0.0, lat, lon, 0.0, ml.MAV_MISSION_TYPE_FENCE))
        code = self._commit(ml.MAV_MISSION_TYPE_FENCE, items)
        if code != ml.MAV_MISSION_ACCEPTED:
            raise ValueError(f"the autopilot refused the preloaded fence (MAV_MISSION_RESULT {code})")

    def _clear(self, mission_type: int) -> Ack:
        if mission_type == ml.MAV_MISSION_TYPE_MISSION:
            self.fe.ap.clear_mission()
            self._waypoint_seqs = []
            self._last_reached_seq = -1
            self._started = False
        elif mission_type == ml.MAV_MISSION_TYPE_FENCE:
            self.fe.ap.clear_fence()
        self._stored[mission_type] = []
        self._last_current = None
        return Ack.accepted()

    def retry(self, now: float) -> None:
        """Ask again for items that did not come; cancel an upload after ``RETRIES``."""
        for mtype, up in list(self._uploads.items()):
            if now - up.last_request_wall_s < RETRY_S:
                continue
            if up.retries >= RETRIES:
                del self._uploads[mtype]
                self._ack(up.link, up.partner, mtype, ml.MAV_MISSION_OPERATION_CANCELLED)
                continue
            up.retries += 1
            self._request_item(up)

    # ----------------------------------------------------------------- download and clear

    def _on_request_list(self, link: Link, msg, source) -> None:
        items = self._stored.get(msg.mission_type)
        if items is None:
            self._ack(link, source, msg.mission_type, ml.MAV_MISSION_UNSUPPORTED)
            return
        self.fe.send(link, ml.MAVLink_mission_count_message(source[0], source[1], len(items), msg.mission_type))

    def _item_for_download(self, msg, source, link: Link) -> RawItem | None:
        items = self._stored.get(msg.mission_type)
        if items is None or not 0 <= msg.seq < len(items):
            self._ack(link, source, msg.mission_type, ml.MAV_MISSION_INVALID_SEQUENCE)
            return None
        item = items[msg.seq]
        if msg.mission_type == ml.MAV_MISSION_TYPE_MISSION:
            current = self.state(self.fe.ap.status())[0]
            item = dataclasses.replace(item, current=int(item.seq == current))
        return item

    def _on_request_int(self, link: Link, msg, source) -> None:
        item = self._item_for_download(msg, source, link)
        if item is not None:
            self.fe.send(link, item.item_int(source))

    def _on_request(self, link: Link, msg, source) -> None:
        item = self._item_for_download(msg, source, link)
        if item is not None:
            self.fe.send(link, item.item_float(source))

    def _on_clear_all(self, link: Link, msg, source) -> None:
        types = list(self._stored) if msg.mission_type == ml.MAV_MISSION_TYPE_ALL else [msg.mission_type]
        if any(t not in self._stored for t in types):
            self._ack(link, source, msg.mission_type, ml.MAV_MISSION_UNSUPPORTED)
            return
        for t in types:
            self._uploads.pop(t, None)
            self._clear(t)
        self._ack(link, source, msg.mission_type, ml.MAV_MISSION_ACCEPTED)

    def _on_ack(self, link: Link, msg, source) -> None:
        """The end of a download; nothing to do."""

    # ----------------------------------------------------------------- progress

    def set_current(self, seq: int) -> Ack:
        """Fly from the first waypoint at or after uploaded item ``seq``."""
        for i, s in enumerate(self._waypoint_seqs):
            if s >= seq:
                return self.fe.ap.set_mission_current(i)
        return Ack.denied(f"no mission item at or after {seq}")

    def _on_set_current(self, link: Link, msg, source) -> None:
        ack = self.set_current(msg.seq)
        if not ack.ok:
            self.fe.statustext(ack.reason or "cannot set the current mission item", ml.MAV_SEVERITY_WARNING)
        self._last_current = None
        self.progress(self.fe.ap.status())

    def state(self, st: Status) -> tuple[int, int, int, int]:
        """(seq, total, mission_state, mission_mode) for MISSION_CURRENT."""
        items = self._stored[0]
        total = len(items)
        in_mission = st.mode is Mode.MISSION
        if not total:
            return 0, 0, ml.MISSION_STATE_NO_MISSION, int(in_mission)
        if st.mission_finished:
            return items[-1].seq, total, ml.MISSION_STATE_COMPLETE, int(in_mission)
        i = st.mission_current
        seq = self._waypoint_seqs[i] if 0 <= i < len(self._waypoint_seqs) else 0
        if in_mission:
            state = ml.MISSION_STATE_ACTIVE
        else:
            state = ml.MISSION_STATE_PAUSED if self._started else ml.MISSION_STATE_NOT_STARTED
        return seq, total, state, int(in_mission)

    def progress(self, st: Status) -> None:
        """MISSION_CURRENT to every link when it changed."""
        if st.mode is Mode.MISSION:
            self._started = True
        current = self.state(st)
        if current != self._last_current:
            self._last_current = current
            self.fe.broadcast(ml.MAVLink_mission_current_message(*current))

    def on_event(self, ev: Event) -> None:
        """MISSION_ITEM_REACHED for the autopilot's mission events."""
        if ev.kind == "mission_item_reached":
            index = ev.seq
            if index is not None and 0 <= index < len(self._waypoint_seqs):
                self._reached(self._waypoint_seqs[index])
        elif ev.kind == "mission_finished":
            items = self._stored[0]
            if items:
                self._reached(items[-1].seq)

    def _reached(self, seq: int) -> None:
        if seq != self._last_reached_seq:
            self._last_reached_seq = seq
            self.fe.broadcast(ml.MAVLink_mission_item_reached_message(seq))
