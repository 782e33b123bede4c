"""``python -m grader``: the teacher's command line."""

import sys

from grader.cli import main

sys.exit(main())
