"""``python -m victimfusion`` runs the command line."""

from .cli import app

app(prog_name="victimfusion")
