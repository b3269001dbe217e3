"""``python -m iwip_rise_ros``: the ``iwip`` command line."""
import sys

from iwip_rise_ros.tools.cli import main

sys.exit(main())
