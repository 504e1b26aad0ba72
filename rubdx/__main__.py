"""``python -m rubdx``: the same as the ``rubdx`` console command."""
from rubdx.commands.cli import main

main()
