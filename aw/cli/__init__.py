"""The command line, ``python -m aw``: one module per command family (``commands``: design,
margin, simulate and the dispatch; ``bench``, ``iqc``, ``study``, ``sweep``)."""

from aw.cli.commands import main

__all__ = ["main"]
