"""The fake PX4's MAVLink front-end (``Px4Frontend``), one module per job; see ``frontend``."""

from sitl.mavlink.frontend import Px4Frontend
from sitl.mavlink.link import Link
from sitl.mavlink.tlog import TlogWriter

__all__ = ["Link", "Px4Frontend", "TlogWriter"]
