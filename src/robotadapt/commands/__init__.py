"""Subcommands of the ``robotadapt`` command line, one module each (see :mod:`robotadapt.cli`)."""
