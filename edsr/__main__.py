"""``python -m edsr`` is the ``edsr`` command."""

from .cli import main

main()
