"""`python -m rubdx` is the `rubdx` command."""
from rubdx.cli import main

main()
