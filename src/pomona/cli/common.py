"""Shared by the CLI's commands: one-line errors and the stderr console."""

from __future__ import annotations

import functools

import typer

from pomona.errors import PomonaError


def _stderr():
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def _escape(text: str) -> str:
    """The message as plain text (rich would take ``[x, y]`` in it for markup and drop it)."""
    from rich.markup import escape

    return escape(text)


def clean_errors(fn):
    """Decorator: turn a PomonaError into one red line on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except PomonaError as exc:
            _stderr().print(f"[bold red]error:[/] {_escape(str(exc))}", markup=True, soft_wrap=True, highlight=False)
            raise typer.Exit(2) from None
        except OSError as exc:  # a file we were told to write or read: one line, not a traceback
            where = f"{exc.filename}: " if exc.filename else ""
            _stderr().print(f"[bold red]error:[/] {_escape(where + str(exc.strerror or exc))}", markup=True, soft_wrap=True)
            raise typer.Exit(2) from None
        except KeyboardInterrupt as exc:
            _stderr().print(f"interrupted{': ' + str(exc) if str(exc) else ''}", highlight=False)
            raise typer.Exit(130) from None

    return wrapper
