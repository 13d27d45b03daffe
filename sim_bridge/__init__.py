"""The embedded simulator and the bridges to recorded or real sensors."""
