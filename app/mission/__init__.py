"""A whole exploration mission: which services, with which settings, run until done, and its results."""
