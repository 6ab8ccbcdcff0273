"""The ``cfpath`` command line (console script ``cfpath = "cfpath.cli:main"``, also ``python -m cfpath.cli``).

Modules: :mod:`~cfpath.cli.commands` (the parser and the demo, plan, view and info commands), :mod:`~cfpath.cli.demo`
(the demo's scenarios and its moving-obstacle run), :mod:`~cfpath.cli.moving` (``cfpath demo --moving``),
:mod:`~cfpath.cli.sweep` (``cfpath sweep``) and :mod:`~cfpath.cli.info` (``cfpath info``'s text). Nothing in the
library imports this package. Tests that replace a command's helper patch :mod:`cfpath.cli.commands`, the module that
reads it (``main`` and ``build_parser`` here are the same functions, re-exported).
"""

from .commands import build_parser, main

__all__ = ["build_parser", "main"]
