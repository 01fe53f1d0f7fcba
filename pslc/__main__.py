import sys

from pslc.cli import main

sys.exit(main())
