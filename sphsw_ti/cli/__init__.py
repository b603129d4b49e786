"""The ``sphsw`` command."""
from .commands import main

__all__ = ["main"]
