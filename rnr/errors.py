"""Errors raised on bad input; every message names the file, frame, topic or key."""


class DataError(ValueError):
    """Input data is missing, corrupt or inconsistent (the message says where)."""
