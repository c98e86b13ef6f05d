"""``python -m metaopt``: see :mod:`metaopt.cli`."""

from metaopt.cli import main

if __name__ == "__main__":
    main()
