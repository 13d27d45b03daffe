"""Supervisor: the navigation loop (goals, expiry, taboo regions, explored region, relocation, completion)."""
