"""``python -m ccgame``: the ``ccgame`` command line (:func:`nash.cli.main.main`)."""

import sys

from nash.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
