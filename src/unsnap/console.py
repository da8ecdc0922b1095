"""How every `unsnap` command reports an error on its console."""

from __future__ import annotations

from rich.console import Console


def print_error(console: Console, error: object) -> None:
    """Print "error: <error>" in red. The error goes in as an object, never inside the
    markup string: rich would read "[dataset]" in an install hint, or "[x]" in a path,
    as markup and drop it."""
    console.print("[red]error:[/red]", error)
