"""``python -m singscan.cli``: the ``singscan`` command."""

from . import main

if __name__ == "__main__":
    main()
