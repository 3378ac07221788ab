"""``python -m falsification`` runs the ``falsify`` command (as ``edsr falsify`` does)."""

from .cli import falsify

falsify(prog_name="falsify")
