"""
Progress bars of the long commands (experiment, reproduce, tune), through tqdm.

On stderr, with rate and ETA, shown when stderr is a terminal or ``IWIP_PROGRESS`` is set
(``IWIP_PROGRESS=0`` hides it). A bar ends its line when it closes, so whatever is printed
next starts on a line of its own; ``note`` prints a line above a running bar.
"""
import os
import sys

from tqdm import tqdm

# A bar over seconds of sim time: "experiment: 40%|####      | 4.0/10.0 s [00:03<00:04]".
SIM_SECONDS = ('{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s '
               '[{elapsed}<{remaining}]')


def enabled() -> bool:
    """Whether bars are shown: ``IWIP_PROGRESS`` if set, else whether stderr is a terminal."""
    flag = os.environ.get('IWIP_PROGRESS')
    if flag is not None:
        return flag not in ('', '0')
    return sys.stderr.isatty()


def bar(total: float, desc: str, unit: str = 'it', fmt: str = None, show: bool = True) -> tqdm:
    """Open a bar of ``total`` units (hidden unless ``show``); close it, or use ``with``."""
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=True,
                disable=not (show and enabled()), dynamic_ncols=True, bar_format=fmt)


def note(text: str) -> None:
    """Print a line to stderr without breaking a running bar."""
    tqdm.write(text, file=sys.stderr)
