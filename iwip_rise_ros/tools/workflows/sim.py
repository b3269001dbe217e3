"""``iwip sim``: the offline closed loop (plant, sensor, estimator, controller) without ROS."""
import csv
import json
import sys

from ..cli import add_run_arguments, describe_from_args
from ..helpers.summary import format_table, json_ready
from ...core.simulation import CSV_COLUMNS, simulate_with_result
from ...recording.provenance import provenance


def add_arguments(parser):
    """Declare the flags of ``iwip sim``."""
    add_run_arguments(parser)
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--csv', metavar='FILE', help='write one row per control period')


def run(args) -> int:
    """Run ``iwip sim``; exit code 0, or 1 if the pendulum fell."""
    csv_file = None
    if args.csv:
        try:
            csv_file = open(args.csv, 'w', newline='')
        except OSError as exc:
            raise ValueError(f'--csv {args.csv}: {exc.strerror}') from None
    result, out = simulate_with_result(describe_from_args(args))
    if csv_file:
        with csv_file as handle:
            writer = csv.writer(handle)
            writer.writerow(CSV_COLUMNS)
            rows = zip(*(result.columns[name] for name in CSV_COLUMNS))
            writer.writerows([f'{v:.10g}' for v in row] for row in rows)
    if args.json:
        out['provenance'] = provenance()
        json.dump(json_ready(out), sys.stdout)
        print()
    else:
        print(format_table(out))
    return 1 if result.fell else 0
