"""The one exception hierarchy of unsnap: every error the package raises on purpose is an
`UnsnapError`, so callers can catch ours without catching programming mistakes."""

from __future__ import annotations

from pathlib import Path


class UnsnapError(Exception):
    """Base class of every error unsnap raises on purpose."""


class ConfigError(UnsnapError, ValueError):
    """A configuration or input file is malformed: names the file, the field and what is allowed."""

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None):
        self.source = source
        self.field = field
        where = ""
        if source is not None:
            where += f"{source}: "
        if field is not None:
            where += f"{field}: "
        super().__init__(where + message)


class MeshError(UnsnapError, ValueError):
    """A mesh cannot be used as given (missing, empty, not watertight where it must be)."""


class HardwareError(UnsnapError, RuntimeError):
    """A device is missing, disconnected, stale or reported a fault."""


class MissingDependencyError(UnsnapError, ImportError):
    """An optional library is not installed; the message names the extra that provides it."""

    def __init__(self, package: str, extra: str, purpose: str, *, hint: str | None = None):
        how = hint if hint is not None else f"Install it with: pip install 'unsnap[{extra}]'"
        super().__init__(
            f"{purpose} needs the Python package {package!r}, which is not installed. {how}"
        )
        self.package = package
        self.extra = extra


class NotConnectedError(HardwareError):
    """A device method was called before `connect()` or after `disconnect()`."""


def check_range(
    value: float | str,
    *,
    field: str,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    unit: str = "",
    source: str | None = None,
) -> float:
    """Return `value` as a float, or raise `ConfigError` naming the field and allowed range."""
    import math

    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"expected a number, got {value!r}", source=source, field=field) from None
    lo_ok = low is None or (v >= low if low_inclusive else v > low)
    hi_ok = high is None or (v <= high if high_inclusive else v < high)
    if math.isnan(v) or not (lo_ok and hi_ok):
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        brackets = (
            ("[" if low_inclusive else "(") + f"{lo}, {hi}" + ("]" if high_inclusive else ")")
        )
        u = f" {unit}" if unit else ""
        raise ConfigError(
            f"{v:g}{u} is outside the allowed range {brackets}{u}", source=source, field=field
        )
    return v


def check_output_file(path: str | Path, *, field: str, source: str | None = None) -> Path:
    """Return `path` if a file can be written there (its folder exists and takes a file, or
    can be made); else raise `ConfigError` naming the field, the path and why not.

    Meant to run before any long work, so a bad destination fails at once and not after
    the work is done. Leaves nothing behind (it creates no folder).
    """
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{str(p)!r} is a folder; give a file name", source=source, field=field)
    _check_writable(p, p.parent, field=field, source=source)
    return p


def check_output_dir(path: str | Path, *, field: str, source: str | None = None) -> Path:
    """Return `path` if files can be written in it, or in the folders a writer would make
    for it; else raise `ConfigError` naming the field, the path and why not. Creates nothing."""
    d = Path(path)
    _check_writable(d, d, field=field, source=source)
    return d


def _check_writable(target: Path, folder: Path, *, field: str, source: str | None) -> None:
    import os
    import tempfile

    existing = next((a for a in (folder, *folder.parents) if a.exists()), Path("."))
    if not existing.is_dir():
        raise ConfigError(
            f"cannot write {str(target)!r}: {str(existing)!r} is a file, not a folder",
            source=source,
            field=field,
        )
    try:  # os.access says yes to root in /proc and on read-only mounts; a real file does not lie
        fd, tmp = tempfile.mkstemp(dir=existing, prefix=".unsnap-write-check-")
    except OSError as e:
        raise ConfigError(
            f"cannot write {str(target)!r}: cannot create a file in {str(existing)!r} "
            f"({e.strerror or e})",
            source=source,
            field=field,
        ) from None
    os.close(fd)
    os.unlink(tmp)
