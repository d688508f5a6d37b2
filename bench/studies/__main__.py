"""``python -m bench.studies [NAME ...] [--quick]``: run studies, write bench/results/*.json."""
import sys

from bench.studies import main

sys.exit(main())
