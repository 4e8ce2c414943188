"""The `ridesweep` command of the Python package: the same command line as the binary."""

import sys

from . import _ridesweep


def main() -> int:
    try:
        _ridesweep.cli(["ridesweep", *sys.argv[1:]])
    except (RuntimeError, ValueError) as e:  # ValidationError is a ValueError
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
