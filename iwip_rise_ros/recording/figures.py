"""
PNG figures of recorded runs in the style of the paper's Figures 3, 4, 6, 7 and 9.

Drawn with matplotlib's Agg canvas (no display, no pyplot state). ``write_figures`` takes
one or more ``bag_read.BagData`` and writes:

- ``states.png``: (a) theta1, (b) theta1_dot, (c) wheel speed, (d) torque and disturbance,
  one line a run (true state): the analogue of Figures 3, 4 and 9;
- ``theta1.png``: theta1 measured (solid) against estimated (dashed); theta1_dot true (solid)
  against estimated (dashed), with the numerical derivative of the measured angle (dotted,
  allowed to leave the frame); given ``zoom``, zoomed panels: Figure 6;
- ``wheel_speed.png``: the wheel speed;
- ``torque.png``: the commanded torque of each run with the disturbance, zoomed too:
  Figure 7;
- ``controller_state.png`` (bags with ``controller_state``): e2 and v_f of RISE, s of SMC,
  per controller, only where it answered.

A TORA's or an acrobot's bag (``BagData.system``) is drawn in its q1 and q2, labelled so.
Every time axis marks the controller switches of the run (``switches.answers``) with a
dotted vertical line.
"""
from pathlib import Path

import numpy as np

from .switches import answers
from ..core.systems import SYSTEMS

STYLE = {'font.family': 'serif', 'font.size': 9, 'axes.grid': True, 'grid.alpha': 0.4,
         'lines.linewidth': 1.0, 'legend.fontsize': 8}


def _canvas(rows: int, cols: int, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(7.0 if cols > 1 else 6.0, height), layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes.ravel()


def _label(ax, letter: str, ylabel: str, xlabel: str = 'time [s]'):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(f'({letter})', loc='left', fontsize=9)


def _fit(ax, zoom=None):
    """
    Fit the y range to the lines inside ``zoom`` (or everywhere), ignoring raw ones.

    Lines with gid 'raw' (the noisy numerical derivative) may leave the frame.
    """
    if zoom is not None:
        ax.set_xlim(*zoom)
    lows, highs = [], []
    for line in ax.get_lines():
        if line.get_gid() == 'raw':
            continue
        t, y = (np.asarray(v, dtype=float) for v in line.get_data())
        inside = np.isfinite(y)
        if zoom is not None:
            inside &= (t >= zoom[0]) & (t <= zoom[1])
        if inside.any():
            lows.append(y[inside].min())
            highs.append(y[inside].max())
    if lows:
        low, high = min(lows), max(highs)
        pad = 0.05 * (high - low) or 1e-6
        ax.set_ylim(low - pad, high + pad)


def axis_labels(system: str) -> tuple:
    """Return the y labels of q1, q1' and q2' of ``system`` (the IWIP's theta1, theta2)."""
    if system == 'iwip':
        return r'$\theta_1$ [rad]', r'$\dot\theta_1$ [rad/s]', r'$\dot\theta_2$ [rad/s]'
    unactuated, actuated = SYSTEMS[system].units
    return (f'$q_1$ [{unactuated}]', rf'$\dot q_1$ [{unactuated}/s]',
            rf'$\dot q_2$ [{actuated}/s]')


def _truth(run):
    """(t, q1, q1', q2', applied torque) of a run's ground truth (its system's), or None."""
    truth = run.get('ground_truth/joint_states')
    if truth is None:
        return None
    unactuated, actuated = run.joints
    return (truth.t, truth.joint('position', unactuated), truth.joint('velocity', unactuated),
            truth.joint('velocity', actuated), truth.joint('effort', actuated))


def _torque(run):
    """(t, torque) commanded on ``effort``, else the applied torque of the ground truth."""
    effort = run.get('effort')
    if effort is not None:
        return effort.t, effort.value
    truth = _truth(run)
    return (truth[0], truth[4]) if truth is not None else None


def _numerical_derivative(t, x):
    d = np.full(t.shape, np.nan)
    dt = np.diff(t)
    ok = dt > 0
    d[1:][ok] = np.diff(x)[ok] / dt[ok]
    return d


def _states(runs, labels, path):
    fig, (a, b, c, d) = _canvas(2, 2, 5.2)
    for run, label in zip(runs, labels):
        truth = _truth(run)
        if truth is not None:
            t, theta1, theta1_dot, wheel, _ = truth
            a.plot(t, theta1, label=label)
            b.plot(t, theta1_dot, label=label)
            c.plot(t, wheel, label=label)
        torque = _torque(run)
        if torque is not None:
            d.plot(*torque, label=f'{label} torque')
    _disturbance(d, runs[0])
    for ax, letter, ylabel in zip((a, b, c, d), 'abcd',
                                  axis_labels(runs[0].system) + ('torque [N m]',)):
        _label(ax, letter, ylabel)
        if ax.get_lines():
            ax.legend(loc='best')
    return path, fig


def _disturbance(ax, run):
    disturbance = run.get('disturbance')
    if disturbance is not None and np.any(disturbance.value != 0.0):
        ax.plot(disturbance.t, disturbance.value, 'k--', linewidth=0.8, label='disturbance')


def _theta(runs, labels, path, zoom):
    fig, axes = _canvas(2 if zoom else 1, 2, 5.2 if zoom else 2.8)
    pairs = [(axes[0], axes[2]), (axes[1], axes[3])] if zoom else [(axes[0],), (axes[1],)]
    drawn = False
    for i, (run, label) in enumerate(zip(runs, labels)):
        colour = f'C{i}'
        measured, estimated = run.get('joint_states'), run.get('estimated_joint_states')
        truth = _truth(run)
        unactuated = run.joints[0]
        for ax in pairs[0]:
            if measured is not None:
                ax.plot(measured.t, measured.joint('position', unactuated), color=colour,
                        alpha=0.6)
            if estimated is not None:
                ax.plot(estimated.t, estimated.joint('position', unactuated), '--',
                        color=colour, linewidth=1.3)
        for ax in pairs[1]:
            if measured is not None:
                ax.plot(measured.t, _numerical_derivative(
                    measured.t, measured.joint('position', unactuated)), ':', color=colour,
                    linewidth=0.6, alpha=0.3, gid='raw')
            if truth is not None:
                ax.plot(truth[0], truth[2], color=colour, alpha=0.6)
            if estimated is not None:
                ax.plot(estimated.t, estimated.joint('velocity', unactuated), '--',
                        color=colour, linewidth=1.3)
        drawn = drawn or measured is not None or estimated is not None
    letters = iter('abcd')
    for ax, ylabel in zip(axes, axis_labels(runs[0].system)[:2] * 2):
        _label(ax, next(letters), ylabel)
    for ax in axes[1::2]:
        _fit(ax)
    if zoom:
        for ax in axes[2:]:
            _fit(ax, zoom)
    _legend(axes[0], labels, (('-', 'measured'), ('--', 'estimated')))
    _legend(axes[1], labels, (('-', 'true'), ('--', 'estimated'),
                              (':', 'numerical derivative')))
    if not drawn:
        return None
    return path, fig


def _legend(ax, labels, styles):
    """One entry a run (its colour) and one a line style (black)."""
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], color=f'C{i}', label=label) for i, label in enumerate(labels)]
    handles += [Line2D([], [], color='k', linestyle=style, label=name) for style, name in styles]
    ax.legend(handles=handles, loc='best')


def _wheel(runs, labels, path):
    fig, (ax,) = _canvas(1, 1, 2.8)
    for run, label in zip(runs, labels):
        truth = _truth(run)
        measured = run.get('joint_states')
        if truth is not None:
            ax.plot(truth[0], truth[3], label=label)
        elif measured is not None:
            ax.plot(measured.t, measured.joint('velocity', run.joints[1]),
                    label=f'{label} measured')
    if not ax.get_lines():
        return None
    system = runs[0].system
    _label(ax, 'a', ('wheel speed ' if system == 'iwip' else f'{runs[0].joints[1]} speed ')
           + axis_labels(system)[2])
    ax.legend(loc='best')
    return path, fig


def _torque_figure(runs, labels, path, zoom):
    fig, axes = _canvas(1, 2 if zoom else 1, 2.8)
    for ax in axes:
        for run, label in zip(runs, labels):
            torque = _torque(run)
            if torque is not None:
                ax.plot(*torque, label=label)
        _disturbance(ax, runs[0])
    if not axes[0].get_lines():
        return None
    for ax, letter in zip(axes, 'ab'):
        _label(ax, letter, 'torque [N m]')
    if zoom:
        _fit(axes[1], zoom)
    axes[0].legend(loc='best')
    return path, fig


def write_figures(runs, directory, labels=None, zoom=None) -> list:
    """
    Write the PNG figures of ``runs`` (a BagData or a list) into ``directory``.

    ``labels`` name the runs (default: the bag directory names); ``zoom`` = (t0, t1) adds
    zoomed panels. Returns the paths written; a figure with no data to show is skipped.
    """
    from matplotlib import rc_context
    runs = list(runs) if isinstance(runs, (list, tuple)) else [runs]
    labels = list(labels) if labels is not None else [run.path.name for run in runs]
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    switches = [[s.t for s in answers(run).switches] for run in runs]

    def marked(path):
        """Mark the switches of every run on the figure's axes, then save it."""
        fig = path[1] if isinstance(path, tuple) else None
        if fig is None:
            return path
        for ax in fig.axes:
            for i, times in enumerate(switches):
                for t in times:
                    ax.axvline(t, color=f'C{i}', linestyle=':', linewidth=0.8)
        fig.savefig(path[0], dpi=120)
        return path[0]

    with rc_context(STYLE):
        written = [marked(_states(runs, labels, directory / 'states.png')),
                   marked(_theta(runs, labels, directory / 'theta1.png', zoom)),
                   marked(_wheel(runs, labels, directory / 'wheel_speed.png')),
                   marked(_torque_figure(runs, labels, directory / 'torque.png', zoom)),
                   marked(_controller_state(runs, labels,
                                            directory / 'controller_state.png'))]
    return [path for path in written if path is not None]


def _controller_state(runs, labels, path):
    """e2 and v_f (RISE), s (SMC) of each controller, where it answered."""
    fig, (a, b) = _canvas(2, 1, 4.6)
    for run, label in zip(runs, labels):
        for node, state in (run.get('controller_state') or {}).items():
            answered = state.signal('active') > 0.5
            t = np.where(answered, state.t, np.nan)
            name = node.rsplit('/', 1)[-1]
            if 'e2' in state.labels:
                a.plot(t, state.signal('e2'), label=f'{label} {name} e2')
                b.plot(t, state.signal('v_f'), label=f'{label} {name} v_f')
            if 's' in state.labels:
                a.plot(t, state.signal('s'), label=f'{label} {name} s')
    if not a.get_lines():
        return None
    _label(a, 'a', 'e2, s [rad/s]')
    _label(b, 'b', 'v_f')
    for ax in (a, b):
        if ax.get_lines():
            ax.legend(loc='best')
    return path, fig
