"""Errors of the two-machine transport: a malformed message, or a peer that cannot be reached."""

from __future__ import annotations

from unsnap.errors import HardwareError, UnsnapError


class MessageError(UnsnapError, ValueError):
    """A received message is not what its schema says (unknown schema, newer version, missing or
    malformed field). The message names the schema and the field."""

    def __init__(self, message: str, *, schema: str | None = None, field: str | None = None):
        self.schema = schema
        self.field = field
        where = ""
        if schema is not None:
            where += f"{schema}: "
        if field is not None:
            where += f"{field}: "
        super().__init__(where + message)


class LinkError(HardwareError):
    """The zenoh session cannot be opened as configured (for example the listen port is taken)."""


class PeerUnreachableError(LinkError):
    """No peer answered at the configured endpoints within the timeout, or the other side never
    started publishing."""


__all__ = ["LinkError", "MessageError", "PeerUnreachableError"]
