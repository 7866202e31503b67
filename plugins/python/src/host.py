"""The Python side of flowgrasp's `python` operator.

The Rust core calls this module: it loads the user's module, builds their object, calls it
per batch and turns what it returns into event bytes (16-byte records, dv-processing's
layout) and JSON records. Keeping the conversions here keeps the Rust side small.
"""

import importlib
import importlib.util
import inspect
import json
import os
import site
import sys
import traceback

# An embedded interpreter does not see an activated virtual environment by itself.
_venv = os.environ.get("VIRTUAL_ENV")
if _venv:
    site.addsitedir(
        os.path.join(
            _venv,
            "lib",
            f"python{sys.version_info.major}.{sys.version_info.minor}",
            "site-packages",
        )
    )

import numpy as np  # noqa: E402  (after the venv is on the path)

# dv-processing 2.0.4's EventStore.numpy() dtype: 16-byte aligned records.
EVENT_DTYPE = np.dtype(
    {
        "names": ["timestamp", "x", "y", "polarity"],
        "formats": ["<i8", "<i2", "<i2", "i1"],
        "offsets": [0, 8, 10, 12],
        "itemsize": 16,
    }
)

INPUTS = {"in"}
OUTPUTS = {"events": "events", "records": "records"}
RETURNS = (
    "return events (a structured array with timestamp, x, y, polarity, a boolean mask "
    "over the input events, or a dv-processing EventStore), records (a dict or a list of "
    "dicts), a tuple of those, or None"
)



def _as_python(data, kind):
    if kind == "point_cloud":
        return np.asarray(data["points"], dtype=np.float64).reshape(-1, 3)
    return data

class Problem(Exception):
    """A problem with one parameter of the node: (param, rest of the sentence)."""

    def __init__(self, param, message):
        super().__init__(message)
        self.param = param
        self.message = message


def _is_path(module):
    return module.endswith(".py") or "/" in module or os.sep in module


def load_module(module, base_dir):
    if not _is_path(module):
        try:
            return importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name == module:
                raise Problem("module", f"names no importable module '{module}' (sys.path: {sys.path})")
            raise
    path = os.path.abspath(os.path.join(base_dir, module))
    if not os.path.isfile(path):
        raise Problem("module", f"names no file: {path}")
    name = os.path.splitext(os.path.basename(path))[0]
    loaded = sys.modules.get(name)
    if loaded is not None and getattr(loaded, "__file__", None) == path:
        return loaded
    # Its folder goes on the path so that it can import the modules beside it.
    folder = os.path.dirname(path)
    if folder not in sys.path:
        sys.path.insert(0, folder)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod


def _target(mod, cls, function):
    if (cls is None) == (function is None):
        raise Problem("class", "or 'function': give exactly one of them")
    param, name = ("class", cls) if cls is not None else ("function", function)
    target = getattr(mod, name, None)
    if target is None:
        raise Problem(param, f"names nothing in {mod.__name__} ({getattr(mod, '__file__', '')})")
    if param == "class" and not inspect.isclass(target):
        raise Problem(param, f"names {type(target).__name__} '{name}', not a class")
    if param == "function" and (inspect.isclass(target) or not callable(target)):
        raise Problem(param, f"names {type(target).__name__} '{name}', not a function")
    return param, name, target


def _declared_ports(target, kinds):
    """The input kind the class declares (or None); refuses ports the operator lacks."""
    declared_in = getattr(target, "inputs", None) or {}
    declared_out = getattr(target, "outputs", None) or {}
    for attr, ports in (("inputs", declared_in), ("outputs", declared_out)):
        if not isinstance(ports, dict):
            raise Problem("class", f"declares {attr} = {ports!r}: a dict of port name to kind")
    for port, kind in declared_in.items():
        if port not in INPUTS:
            raise Problem("class", f"declares input '{port}': the python operator's input is 'in'")
        if kind not in kinds:
            raise Problem("class", f"declares input 'in' of kind '{kind}' (kinds: {', '.join(kinds)})")
    for port, kind in declared_out.items():
        if port not in OUTPUTS:
            raise Problem("class", f"declares output '{port}': the python operator's outputs are events and records")
        if kind != OUTPUTS[port]:
            raise Problem("class", f"declares output '{port}' of kind '{kind}': it carries {OUTPUTS[port]}")
    return declared_in.get("in")


def _check_params(param, name, target, params):
    try:
        signature = inspect.signature(target)
    except (TypeError, ValueError):
        return
    try:
        if param == "class":
            signature.bind(**params)
        else:
            signature.bind(None, **params)
    except TypeError as e:
        raise Problem("params", f"does not fit {name}{signature}: {e}")


def check(module, base_dir, cls, function, params_json, kinds):
    """What `flowgrasp check` can tell before a run: [(param, message)]."""
    params = json.loads(params_json)
    try:
        mod = load_module(module, base_dir)
        param, name, target = _target(mod, cls, function)
        if param == "class":
            _declared_ports(target, kinds)
        _check_params(param, name, target, params)
    except Problem as p:
        return [(p.param, p.message)]
    except BaseException as e:
        return [("module", f"cannot be loaded: {describe_error(e, None)}")]
    return []


def describe_error(exc, user_file):
    """FILE:LINE: in FUNCTION: TYPE: MESSAGE, at the user's innermost frame."""
    if isinstance(exc, SyntaxError) and exc.filename:
        return f"{exc.filename}:{exc.lineno}: SyntaxError: {exc.msg}"
    frames = traceback.extract_tb(exc.__traceback__)
    frames = [f for f in frames if f.filename != __file__]
    mine = [f for f in frames if user_file is not None and os.path.abspath(f.filename) == user_file]
    frame = (mine or frames or [None])[-1]
    what = f"{type(exc).__name__}: {exc}"
    if frame is None:
        return what
    return f"{frame.filename}:{frame.lineno}: in {frame.name}: {what}"


def _plain(value):
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"a record holds {type(value).__name__}, which is not JSON")


def _event_bytes(array):
    names = array.dtype.names or ()
    missing = [n for n in EVENT_DTYPE.names if n not in names]
    if missing:
        raise TypeError(
            f"returned events lack the field(s) {', '.join(missing)} "
            "(events have timestamp, x, y, polarity)"
        )
    if array.dtype == EVENT_DTYPE:
        return np.ascontiguousarray(array).tobytes()
    out = np.empty(len(array), EVENT_DTYPE)
    for n in EVENT_DTYPE.names:
        out[n] = array[n]
    return out.tobytes()


def make_node(*args):
    """(Node, None, None), or (None, param, problem), or (None, None, error)."""
    try:
        return Node(*args), None, None
    except Problem as p:
        return None, p.param, p.message
    except Exception as e:
        return None, None, describe_error(e, None)


class Node:
    """One node: the user's object and how to call it."""

    def __init__(self, module, base_dir, cls, function, params_json, kinds):
        params = json.loads(params_json)
        mod = load_module(module, base_dir)
        self.file = os.path.abspath(getattr(mod, "__file__", "") or "")
        param, name, target = _target(mod, cls, function)
        self.input_kind = None
        self.on_frontier_hook = self.on_end_hook = None
        if param == "class":
            self.input_kind = _declared_ports(target, kinds)
            obj = target(**params)
            self.process = getattr(obj, "process", None)
            if not callable(self.process):
                raise Problem("class", f"{name} has no method process(self, batch)")
            self.on_frontier_hook = getattr(obj, "on_frontier", None)
            self.on_end_hook = getattr(obj, "on_end", None)
        else:
            self.process = lambda batch: target(batch, **params)
        self.has_hooks = self.on_frontier_hook is not None or self.on_end_hook is not None

    # Each call returns (event bytes or None, JSON text of a list of records or None, the
    # error as FILE:LINE: in FUNCTION: TYPE: MESSAGE or None); the error is formatted here,
    # where the traceback is at hand.

    def events(self, buffer):
        """A batch of events, as dv-processing's structured array (writable)."""
        return self._guarded(lambda: self.process(np.frombuffer(buffer, EVENT_DTYPE)), buffer)

    def value(self, text, kind):
        """Any other payload, as plain Python objects; a point cloud as an (N, 3) float64
        array of its points (metres), as NumPy code for clouds expects."""
        return self._guarded(lambda: self.process(_as_python(json.loads(text), kind)), None)

    def frontier(self, frontier):
        if self.on_frontier_hook is None:
            return None, None, None
        return self._guarded(lambda: self.on_frontier_hook(frontier), None)

    def end(self):
        if self.on_end_hook is None:
            return None, None, None
        return self._guarded(self.on_end_hook, None)

    def _guarded(self, call, buffer):
        try:
            return (*self._outputs(call(), buffer), None)
        except Exception as e:
            return None, None, describe_error(e, self.file)

    def _outputs(self, result, buffer):
        """(event bytes or None, JSON text of a list of records or None)."""
        events, records = None, []
        for item in result if isinstance(result, tuple) else (result,):
            if item is None:
                continue
            if hasattr(item, "numpy") and callable(item.numpy) and not isinstance(item, np.ndarray):
                item = item.numpy()  # a dv-processing EventStore
            if isinstance(item, np.ndarray) and item.dtype == np.bool_:
                if buffer is None:
                    raise TypeError("returned a boolean mask, but there are no input events to mask")
                batch = np.frombuffer(buffer, EVENT_DTYPE)
                if item.shape != batch.shape:
                    raise TypeError(f"returned a mask of shape {item.shape} for {len(batch)} events")
                item = batch[item]
            if isinstance(item, np.ndarray) and item.dtype.names:
                if events is not None:
                    raise TypeError("returned events twice")
                events = _event_bytes(item)
            elif isinstance(item, dict):
                records.append(item)
            elif isinstance(item, list) and all(isinstance(r, dict) for r in item):
                records.extend(item)
            else:
                raise TypeError(f"returned {type(item).__name__}: {RETURNS}")
        text = json.dumps(records, default=_plain, allow_nan=False) if records else None
        return events, text
