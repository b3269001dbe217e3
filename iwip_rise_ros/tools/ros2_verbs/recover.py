"""``iwip recover``: rebuild a readable bag from a killed recording."""
from ...recording.bag_recover import recover


def add_arguments(parser) -> None:
    """Arguments of ``iwip recover``."""
    parser.add_argument('bag', help='bag directory of a killed mcap recording')


def run(args) -> int:
    """``iwip recover BAG``: rebuild the bag, print what it holds."""
    counts = recover(args.bag)
    total = sum(counts.values())
    listing = ', '.join(f'{topic.lstrip("/")} {n}' for topic, n in sorted(counts.items()))
    print(f'recovered {total} messages into {args.bag} ({listing})')
    return 0
