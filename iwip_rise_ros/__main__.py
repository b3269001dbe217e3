"""``python -m iwip_rise_ros``: the ``iwip`` command line."""
import sys

from iwip_rise_ros.tools.cli import main

if __name__ == '__main__':   # not when a spawned worker process (Dask) re-imports it
    sys.exit(main())
