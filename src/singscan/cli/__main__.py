"""``python -m singscan.cli``: the ``singscan`` command."""

from singscan.cli import main

if __name__ == "__main__":
    main()
