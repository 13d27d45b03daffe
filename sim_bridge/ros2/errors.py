"""The one error every conversion raises: a short reason (the counter's name) and a clear message."""


class ConversionError(ValueError):
    """A ROS message (or its bytes) that cannot become an SGE message; ``reason`` names the counter."""

    def __init__(self, reason: str, detail: str):
        super().__init__(detail)
        self.reason = reason
