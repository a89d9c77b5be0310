import sys

from olistvrp.cli import main

sys.exit(main())
