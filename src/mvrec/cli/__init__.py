"""The ``mvrec`` command line: parsing and one call per subcommand, no logic (STYLE §14)."""

from __future__ import annotations

from mvrec.cli._main import main

__all__ = ["main"]
