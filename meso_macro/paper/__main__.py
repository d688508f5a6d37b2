"""``python -m meso_macro.paper DIR``: DIR/report.md from the artifacts ``make paper`` wrote."""
import sys

from .report import main

sys.exit(main())
