"""``python -m rpm_ros.cli``: the ``rpm-ros`` command where its console script is not installed."""

import sys

from rpm_ros.cli import main

if __name__ == '__main__':
    sys.exit(main())
