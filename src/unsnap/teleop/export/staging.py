"""Atomic output: an export is written into a hidden staging folder beside `out` and renamed
into place only when complete, so an error leaves nothing behind and a reader never sees a
half-written dataset."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from unsnap.errors import ConfigError


def check_out(out: Path, *, overwrite: bool) -> None:
    """Refuse an `out` that exists (unless `overwrite`) or is a file."""
    if out.exists() and not out.is_dir():
        raise ConfigError("exists and is not a directory", source=str(out), field="out")
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise ConfigError(
            "exists and is not empty; choose another --out or pass --overwrite",
            source=str(out),
            field="out",
        )


@contextmanager
def staged(out: Path, *, overwrite: bool) -> Iterator[Path]:
    """Yield a path (not yet existing) to build the output at; on success it becomes `out`
    (replacing an old one when `overwrite`), on any error everything made here is removed."""
    out = Path(out)
    check_out(out, overwrite=overwrite)
    made: list[Path] = []  # parent folders this call creates, removed again on failure
    p = out.parent
    while not p.exists():
        made.append(p)
        p = p.parent
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.partial-"))
    try:
        stage = tmp / "out"
        yield stage
        if not stage.exists():
            raise ConfigError("the exporter wrote nothing", source=str(out))
        if out.exists():
            old = tmp / "old"
            os.replace(out, old)
            try:
                os.replace(stage, out)
            except OSError:
                os.replace(old, out)
                raise
        else:
            os.replace(stage, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for d in made:
            try:
                d.rmdir()
            except OSError:
                break
        raise
    shutil.rmtree(tmp, ignore_errors=True)
