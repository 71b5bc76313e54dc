"""`python -m fwguide` = the `fwguide` command."""

from fwguide.cli import main

main()
