"""
Declared, described, range-checked ROS parameters with atomic validated updates.

A small stand-in for generate_parameter_library: each node's parameters are one
:class:`~iwip_rise_ros.contract.parameters.Table` of the contract, and
:class:`ParameterTable` declares them (description, range, read_only), validates every
change against the whole would-be set, and swaps the object built from it in one piece,
so that a set of values given together is never half-applied.

How a change flows through rclpy (rclpy 7, Jazzy):

1. a pre-set callback turns an integer given for a double parameter into a double and
   marks it, because rclpy would otherwise reject it itself with
   "Wrong parameter type, expected 'Type.DOUBLE' got 'Type.INTEGER'";
2. rclpy checks read_only, the type and the range of the descriptor;
3. the on-set callback rejects marked integers with a reason naming the parameter and
   the fix, builds the new object from the full would-be set (``build`` raises
   ``ValueError`` with the reason) and keeps it;
4. the post-set callback hands that object to ``apply``.

The executor runs these callbacks between samples, so the next sample sees either the
old set or the new one. ``ros2 param set`` and ``ros2 param load`` use the
SetParameters service, which rclpy applies one parameter at a time within one
callback: each step is validated against the full set, and no sample runs in between.
"""
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter

from ..contract.parameters import Spec, SYSTEM, Table
from ..core.systems import node_table


def descriptor(spec: Spec) -> ParameterDescriptor:
    """Return the ParameterDescriptor declared for ``spec``."""
    text = spec.description
    if spec.choices:
        text += ' One of: ' + ', '.join(spec.choices) + '.'
    desc = ParameterDescriptor(name=spec.name, description=text, read_only=spec.read_only)
    if spec.choices:
        desc.additional_constraints = spec.range_text()
    if spec.low is not None and spec.kind is float:
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    if spec.low is not None and spec.kind is int:
        desc.integer_range = [IntegerRange(
            from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return desc


def for_system(node, table: Table) -> Table:
    """
    Declare ``node``'s ``system`` parameter first; return ``table`` for that system.

    Every other row's default can depend on it (core.systems.node_table); an unknown
    system raises ValueError naming the known ones.
    """
    spec = table['system']
    value = node.declare_parameter(spec.name, spec.default, descriptor(spec)).value
    return node_table(table.node, spec.check(value))


class ParameterTable:
    """
    Declare ``table`` on ``node``; keep ``values``; validate and apply changes atomically.

    ``build(values)`` turns a complete set of values into the object the node uses and
    raises ``ValueError`` (the reason) when the set is invalid; ``apply(obj)`` installs it.
    ``view`` is the current set as the table's frozen dataclass (``Table.view``); with
    ``typed``, ``build`` is given that view instead of a dict. Invalid values at start-up
    raise ``ValueError`` from the constructor; ``ignored`` lists the overrides (``-p``,
    ``--params-file``) that name a row this node has on another system only, logged.
    """

    def __init__(self, node, table: Table, build, apply, typed: bool = False):
        """Declare every parameter (overrides from --params-file or -p apply), then build."""
        self.specs = table.specs
        self._view_type = table.view_type
        self._typed = typed
        self._build = build
        self._apply = apply
        self._integers_for_doubles = {}
        self._pending = None
        self.values = {}
        for spec in table:
            default = list(spec.default) if spec.kind is tuple else spec.default
            try:
                value = node.get_parameter(spec.name).value if node.has_parameter(spec.name) \
                    else node.declare_parameter(spec.name, default, descriptor(spec)).value
            except ParameterException as exc:
                allowed = spec.range_text()
                raise ValueError(f'parameter {spec.name!r} ({spec.kind_name}'
                                 f'{" in " + allowed if allowed else ""}): {exc}') from exc
            self.values[spec.name] = tuple(value) if spec.kind is tuple else value
        self.view, self.current = self._validate(self.values)
        # rclpy ignores an override naming no declared parameter. One that is this node's
        # row on another system (an IWIP row given to a TORA node) is named, rather than
        # left to go unnoticed; composed's -p for the other nodes of its process is not.
        self.ignored = ()
        if 'system' in self.specs:
            rows = set()
            for system in SYSTEM.choices:
                try:
                    rows |= set(node_table(table.node, system).specs)
                except ValueError:          # the adaptive RISE: the IWIP only
                    continue
            self.ignored = tuple(sorted(set(node._parameter_overrides) & rows
                                        - set(self.specs)))
        if self.ignored:
            node.get_logger().warning(
                f'ignored, {table.node} has them on another system than the '
                f'{self.values["system"]}: {", ".join(self.ignored)}')
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def _validate(self, values: dict) -> tuple:
        """Return (view, built object) of a complete set; ValueError when it is invalid."""
        checked = {name: self.specs[name].check(value) for name, value in values.items()}
        view = self._view_type(**checked)
        return view, self._build(view if self._typed else checked)

    def _pre_set(self, parameters):
        """Turn integers given for doubles into doubles, and remember them for _on_set."""
        self._integers_for_doubles = {}
        out = []
        for param in parameters:
            spec = self.specs.get(param.name)
            if (spec is not None and spec.kind is float
                    and param.type_ == Parameter.Type.INTEGER):
                self._integers_for_doubles[param.name] = param.value
                param = Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
            out.append(param)
        return out

    def _on_set(self, parameters) -> SetParametersResult:
        """Validate the would-be full set; keep the built object for _post_set."""
        marked, self._integers_for_doubles = self._integers_for_doubles, {}
        self._pending = None
        for param in parameters:
            if param.name in marked:
                value = marked[param.name]
                return SetParametersResult(successful=False, reason=(
                    f'{param.name} is a double parameter; got the integer {value}: '
                    f'give it as {float(value)!r}'))
        would_be = dict(self.values)
        for param in parameters:
            if param.name in self.specs:
                value = param.value
                would_be[param.name] = tuple(value) if self.specs[param.name].kind is tuple \
                    else value
        try:
            built = self._validate(would_be)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (would_be, built)
        return SetParametersResult(successful=True)

    def _post_set(self, parameters):
        """Install the set validated by _on_set."""
        if self._pending is None:
            return
        (self.values, (self.view, self.current)), self._pending = self._pending, None
        self._apply(self.current)
