"""`python -m fwguide` = the `fwguide` command."""

from fwguide.console import main

if __name__ == "__main__":  # a worker process started by spawn or forkserver imports this module too
    main()
