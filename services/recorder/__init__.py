"""Recorder: every message on the bus into MCAP, the viewable ones in Foxglove's schemas too, and the
same views live over the Foxglove WebSocket protocol (``sge record``, ``sge viz``)."""
