"""
``iwip param``: list, get, set, describe, dump and load parameters of running nodes.

The ``ros2 param`` verbs over the standard rcl_interfaces services of any node, for the
pip route where ros2cli is not installed. Their lines match ``ros2 param``'s ("Set
parameter successful", "Setting parameter failed: REASON"). ``set`` converts the value
to the parameter's declared type, so ``ks 100`` sets the double 100.0. ``dump`` writes a
params file that ``load`` and ``--ros-args --params-file`` accept; ``load`` skips
read-only parameters with a warning. Exit codes: 0 success, 1 a value the node refused,
2 an unknown node or parameter or a value that is not of the parameter's type.
"""
import sys

from ..cli import UsageError
from ..helpers.ros_session import NotFound, RosSession

VERBS = ('list', 'get', 'set', 'describe', 'dump', 'load')
_TYPE_NAMES = {1: 'boolean', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte array',
               6: 'boolean array', 7: 'integer array', 8: 'double array', 9: 'string array'}
_GET_LABELS = {1: 'Boolean value is', 2: 'Integer value is', 3: 'Double value is',
               4: 'String value is', 5: 'Byte values are', 6: 'Boolean values are',
               7: 'Integer values are', 8: 'Double values are', 9: 'String values are'}


def add_arguments(parser):
    """Declare the verbs of ``iwip param``."""
    parser.add_argument('verb', choices=VERBS)
    parser.add_argument('node', help='node name, e.g. /rise_controller')
    parser.add_argument('args', nargs='*', help='list: -; get/describe: NAME...; '
                        'set: NAME VALUE; load: FILE; dump: -')
    parser.add_argument('--output', help='dump: write the YAML here instead of stdout')
    parser.add_argument('--timeout', type=float, default=5.0,
                        help='seconds to wait for the node and each answer (default 5)')


def to_python(value):
    """Return the Python value of an rcl_interfaces/ParameterValue (None when NOT_SET)."""
    from rclpy.parameter import parameter_value_to_python
    value = parameter_value_to_python(value)
    return list(value) if hasattr(value, '__len__') and not isinstance(value, str) else value


def coerce(name: str, type_: int, value):
    """
    Convert ``value`` (str from the command line, or a YAML value) to declared ``type_``.

    Integers become doubles for a double (and in double arrays); a string parameter takes
    the text as given. Raises UsageError when the value is not of the type.
    """
    import yaml
    raw = value
    if isinstance(value, str) and type_ != 4:
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError:
            value = raw
    wrong = UsageError(f'{name} is a {_TYPE_NAMES.get(type_, "parameter")} parameter; '
                       f'{raw!r} is not one')
    number = (int, float)
    if type_ == 1:
        if not isinstance(value, bool):
            raise wrong
    elif type_ == 2:
        if isinstance(value, bool) or not isinstance(value, int):
            raise wrong
    elif type_ == 3:
        if isinstance(value, bool) or not isinstance(value, number):
            raise wrong
        value = float(value)
    elif type_ == 4:
        value = raw if isinstance(raw, str) else str(raw)
    elif type_ in (6, 7, 8, 9):
        item = {6: bool, 7: int, 8: number, 9: str}[type_]
        if not isinstance(value, list) or not all(
                isinstance(v, item) and (type_ == 6 or not isinstance(v, bool)) for v in value):
            raise wrong
        if type_ == 8:
            value = [float(v) for v in value]
    else:
        raise wrong
    return value


class ParamClient:
    """The parameter services of one node."""

    def __init__(self, session: RosSession, node: str, timeout: float):
        """Wait for ``node``; NotFound when it does not appear."""
        self.session = session
        self.timeout = timeout
        self.node = session.wait_for_node(node, timeout)

    def _call(self, srv, service: str, request):
        return self.session.call(srv, f'{self.node}/{service}', request, self.timeout)

    def names(self) -> list:
        """Return every parameter name of the node, sorted."""
        from rcl_interfaces.srv import ListParameters
        return sorted(self._call(ListParameters, 'list_parameters',
                                 ListParameters.Request()).result.names)

    def get(self, names) -> list:
        """Return the ParameterValues of ``names`` (type 0 when not set)."""
        from rcl_interfaces.srv import GetParameters
        values = list(self._call(GetParameters, 'get_parameters',
                                 GetParameters.Request(names=list(names))).values)
        if len(values) != len(names):
            known = set(self.names())
            missing = [n for n in names if n not in known] or list(names)
            raise NotFound(f'parameter {missing[0]!r} not found on {self.node}')
        return values

    def describe(self, names) -> list:
        """Return the ParameterDescriptors of ``names`` (NotFound for an unknown one)."""
        from rcl_interfaces.srv import DescribeParameters
        response = self._call(DescribeParameters, 'describe_parameters',
                              DescribeParameters.Request(names=list(names)))
        if len(response.descriptors) != len(names):
            known = set(self.names())
            missing = [n for n in names if n not in known]
            raise NotFound(f'parameter {missing[0] if missing else names[0]!r} not found '
                           f'on {self.node}')
        for name, desc in zip(names, response.descriptors):
            if desc.type == 0:
                raise NotFound(f'parameter {name!r} not found on {self.node}')
        return list(response.descriptors)

    def set_values(self, values: dict) -> list:
        """Set ``values`` (already of the declared types) one by one; return the results."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        msgs = [Parameter(name, value=value).to_parameter_msg() for name, value in values.items()]
        return list(self._call(SetParameters, 'set_parameters',
                               SetParameters.Request(parameters=msgs)).results)


def _set_line(result, name: str = None) -> tuple:
    """Return (line, ok) as ``ros2 param set`` (name given: ``ros2 param load``) prints it."""
    subject = f' {name}' if name else ''
    if result.successful:
        line = f'Set parameter{subject} successful'
    else:
        line = f'Set parameter{subject} failed' if name else 'Setting parameter failed'
    if result.reason:
        line += ': ' + ' '.join(result.reason.split())
    return line, result.successful


def describe_lines(desc, value_type: int) -> list:
    """Return the ``ros2 param describe`` lines of one descriptor, with read-only spelled out."""
    lines = [f'Parameter name: {desc.name}',
             f'  Type: {_TYPE_NAMES.get(desc.type or value_type, "not set")}',
             f'  Description: {desc.description}',
             '  Constraints:',
             f'    Read only: {str(desc.read_only).lower()}']
    for bounds in list(desc.floating_point_range) + list(desc.integer_range):
        lines += [f'    Min value: {bounds.from_value}', f'    Max value: {bounds.to_value}']
        if bounds.step:
            lines.append(f'    Step: {bounds.step}')
    if desc.additional_constraints:
        lines.append(f'    Additional constraints: {desc.additional_constraints}')
    if desc.dynamic_typing:
        lines.append('    Dynamic typing')
    return lines


def dump_document(client: ParamClient) -> dict:
    """Return ``{node: {'ros__parameters': values}}`` of every set parameter of the node."""
    names = client.names()
    values = {name: to_python(v) for name, v in zip(names, client.get(names))}
    params = {}
    for name, value in values.items():
        if value is None:
            continue
        node = params
        *parents, leaf = name.split('.')
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return {client.node: {'ros__parameters': params}}


def _flatten(params: dict, prefix: str = '') -> dict:
    out = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def file_parameters(path: str, node: str) -> dict:
    """Return the flat parameters a params file gives ``node`` (``/**`` sections too)."""
    import yaml
    try:
        with open(path) as stream:
            doc = yaml.safe_load(stream)
    except (OSError, yaml.YAMLError) as exc:
        raise UsageError(f'cannot read params file {path}: {" ".join(str(exc).split())}')
    if not isinstance(doc, dict):
        raise UsageError(f'{path}: not a params file (no node: ros__parameters: mapping)')
    values = {}
    for key in ('/**', node.lstrip('/'), node):
        section = doc.get(key)
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            values.update(_flatten(section['ros__parameters']))
    if not values:
        raise UsageError(f'{path} has no ros__parameters for {node}')
    return values


def run(args) -> int:
    """Run one verb; return the exit code."""
    with RosSession() as session:
        client = ParamClient(session, args.node, args.timeout)
        return _VERB_FUNCS[args.verb](client, args)


def _need(args, count: int, usage: str):
    if (len(args.args) < 1) if count < 0 else (len(args.args) != count):
        raise UsageError(f'usage: iwip param {args.verb} NODE {usage}')


def _list(client, args):
    _need(args, 0, '')
    for name in client.names():
        print(f'  {name}')
    return 0


def _get(client, args):
    _need(args, -1, 'NAME...')
    for name, value in zip(args.args, client.get(args.args)):
        if value.type == 0:
            raise NotFound(f'parameter {name!r} not set on {client.node}')
        label = _GET_LABELS[value.type]
        print(f'{label}: {to_python(value)}' if len(args.args) == 1
              else f'{name}: {label[0].lower()}{label[1:]}: {to_python(value)}')
    return 0


def _set(client, args):
    _need(args, 2, 'NAME VALUE')
    name, text = args.args
    (desc,) = client.describe([name])
    if desc.read_only:
        print(f'Setting parameter failed: parameter {name!r} cannot be set because it is '
              'read-only', file=sys.stderr)
        return 1
    (result,) = client.set_values({name: coerce(name, desc.type, text)})
    line, ok = _set_line(result)
    print(line, file=sys.stdout if ok else sys.stderr)
    return 0 if ok else 1


def _describe(client, args):
    _need(args, -1, 'NAME...')
    values = client.get(args.args)
    for desc, value in zip(client.describe(args.args), values):
        print('\n'.join(describe_lines(desc, value.type)))
    return 0


def _dump(client, args):
    import yaml
    _need(args, 0, '[--output FILE]')
    text = yaml.safe_dump(dump_document(client), sort_keys=True, default_flow_style=False)
    if args.output:
        with open(args.output, 'w') as stream:
            stream.write(text)
        print(f'Saving to: {args.output}')
    else:
        sys.stdout.write(text)
    return 0


def _load(client, args):
    _need(args, 1, 'FILE')
    values = file_parameters(args.args[0], client.node)
    names = list(values)
    known = set(client.names())
    unknown = [n for n in names if n not in known]
    if unknown:
        raise NotFound(f'parameter {unknown[0]!r} of {args.args[0]} not found on {client.node}')
    settable = {}
    for name, desc in zip(names, client.describe(names)):
        if desc.read_only:
            print(f'Warning: parameter {name} is read-only; skipped', file=sys.stderr)
        else:
            settable[name] = coerce(name, desc.type, values[name])
    code = 0
    for name, result in zip(settable, client.set_values(settable) if settable else ()):
        line, ok = _set_line(result, name)
        print(line, file=sys.stdout if ok else sys.stderr)
        code = code if ok else 1
    return code


_VERB_FUNCS = {'list': _list, 'get': _get, 'set': _set, 'describe': _describe,
               'dump': _dump, 'load': _load}
