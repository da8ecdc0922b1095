"""Edge validation shared by the perception configs and files: read a YAML mapping and turn
pydantic errors into `ConfigError`s that name the file, the field and what is allowed."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from unsnap.errors import ConfigError

M = TypeVar("M", bound=BaseModel)


def bare_message(e: ConfigError) -> str:
    """The message of `e` without the "source: field: " prefix ConfigError adds."""
    text = str(e)
    for part in (e.source, e.field):
        if part is not None and text.startswith(f"{part}: "):
            text = text[len(part) + 2 :]
    return text


def read_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """Load a YAML file whose top level is a mapping; raise `ConfigError` naming the file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError("file not found", source=str(p)) from None
    except OSError as e:
        raise ConfigError(f"cannot read: {e.strerror}", source=str(p)) from None
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"not a UTF-8 text file (byte {e.start} is {e.object[e.start : e.start + 1]!r})",
            source=str(p),
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"not valid YAML: {e}", source=str(p)) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"expected a mapping at the top level, got {type(data).__name__}", source=str(p)
        )
    return data


def validate_model(cls: type[M], data: Any, *, source: str | None = None, prefix: str = "") -> M:
    """`cls.model_validate(data)`, with the first error re-raised as a `ConfigError` whose
    field is the dotted path (``filter.min_cutoff_hz``) and whose message says what is allowed."""
    try:
        return cls.model_validate(data)
    except ValidationError as e:
        err = e.errors()[0]
        loc = ".".join(str(x) for x in err.get("loc", ()))
        field = f"{prefix}.{loc}" if prefix and loc else (prefix or loc or None)
        msg = err.get("msg", "invalid value")
        if "input" in err and err.get("type") != "missing":
            msg += f" (got {err['input']!r})"
        more = e.error_count() - 1
        if more > 0:
            msg += f"; and {more} more error(s)"
        raise ConfigError(msg, source=source, field=field) from None


def load_model(cls: type[M], path: str | Path, *, key: str | None = None) -> M:
    """Validate the YAML file at `path` (or its `key` section) as `cls`."""
    data: Any = read_yaml_mapping(path)
    if key is not None:
        data = data.get(key, {})
    return validate_model(cls, data, source=str(path), prefix=key or "")
