import sys

from lfd.export.cli import main

sys.exit(main())
