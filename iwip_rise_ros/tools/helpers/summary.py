"""Presentation of run summaries shared by the tools: the metrics table and JSON."""
import math


def format_table(summary_: dict) -> str:
    """Format a human-readable metrics table of a summary."""
    m = summary_['metrics']
    lines = [f"controller {summary_['controller']}, estimator {summary_['estimator']}, "
             f"{summary_['duration']:g} s at {summary_['period'] * 1e3:g} ms, "
             f"fell: {summary_['fell']}",
             f"{'error':<28}{'ISE':>12}{'IAE':>12}{'RMSE':>12}"]
    for key, label in (('tracking', 'e = theta1 - theta1d'), ('theta1', 'e = theta1')):
        e = m[key]
        lines.append(f"{label:<28}{e['ise']:>12.5g}{e['iae']:>12.5g}{e['rmse']:>12.5g}")
    lines.append(f"E_tau {m['e_tau']:.5g}  peak torque {m['peak_torque']:.4g} N m  "
                 f"torque TV {m['torque_tv']:.5g} N m  settling {m['settling_time']:.3g} s")
    f = summary_['final']
    lines.append(f"final theta1 {f['theta1']:.3e} rad, theta1_dot {f['theta1_dot']:.3e} rad/s, "
                 f"wheel {f['wheel_speed']:.3e} rad/s")
    return '\n'.join(lines)


def regulation_text(out: dict) -> str:
    """Two lines of a route-A run's summary (``iwip sim`` and ``iwip experiment``)."""
    fall = f"fell at {out['fall_time']:.3f} s" if out['fell'] else 'did not fall'
    return (f"{out['system']}, {out['controller']} ({out['preset']}), estimator "
            f"{out['estimator']}, {out['duration']:g} s at {out['period'] * 1e3:g} ms: "
            f"{fall}\nmax |q1| over the last second {out['q1_max_last_second']:.3g}, IAE of "
            f"q1 {out['q1_iae']:.3g}, peak torque {out['peak_torque']:.3g} N m")


def json_ready(value):
    """Return ``value`` with NaN and infinities as None, so that it dumps as valid JSON."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
