"""The supervisor's typed failures; the node maps each ``reason`` to a counter and a log line."""

from sge import state_files


class SupervisorError(Exception):
    """Base of the supervisor's failures."""

    reason = "error"


class InvalidInput(SupervisorError):
    reason = "invalid_input"


class StaleStamp(InvalidInput):
    """Stamped far behind the mission clock, and no clock has gone on from there yet (a late or replayed message)."""

    reason = "stale_stamp"


class UnknownGoal(SupervisorError):
    reason = "unknown_goal"


class ClockWentBack(SupervisorError):
    reason = "clock_went_back"


class StaleGoal(UnknownGoal):
    """Status for a goal this supervisor issued earlier and has moved on from (normal, not a fault)."""

    reason = "stale_goal"


class CorruptState(SupervisorError, state_files.CorruptState):
    """A supervisor state file that cannot be read back, or holds what no mission saves."""
