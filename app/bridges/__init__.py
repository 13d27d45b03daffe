"""The bridges' front doors: recording, replay, the live view."""
