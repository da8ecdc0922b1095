"""Re-raising a config error with the file it came from, without repeating the field."""

from __future__ import annotations

from unsnap.errors import ConfigError


def with_source(e: ConfigError, source: str | None) -> ConfigError:
    """`e` again, now naming `source` (the YAML file); unchanged if it already names one."""
    if source is None or e.source is not None:
        return e
    msg = str(e)
    prefix = f"{e.field}: " if e.field is not None else ""
    if prefix and msg.startswith(prefix):
        msg = msg[len(prefix) :]
    return ConfigError(msg, source=source, field=e.field)
