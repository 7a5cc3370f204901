"""Bad input, generated (issue 17 item 8): property-based tests with hypothesis.

Every parameter dataclass of the project (found by walking ``systems/`` and ``diagrams/``, so a
new one is covered without editing this file), the scenario loader (``load_scenario`` with
random YAML documents and random text) and the CLI's ``--set`` get random values. The
property: the input either builds a valid object or raises ``ValueError`` naming the field
(its name, or its dotted path in a scenario); never another exception type, and a valid
object has finite numbers wherever a number belongs, also in what it derives (its properties,
the ``*_kwargs()`` of the scenarios) and after a YAML round trip.

The budget is small and derandomized (CI is reproducible): the file runs in about 27 s (13 s of
CPU) on the 2-core machine under load.
"""
from __future__ import annotations

import contextlib
import dataclasses
import importlib
import inspect
import io
import math
import os
import pkgutil
import types
import typing

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import diagrams
import systems
from diagrams.cli import COMMANDS, main
from diagrams.scenarios import ScenarioError, dump_scenario, load_scenario

#: BAD_INPUT_SCALE=10 searches ten times longer (a local hunt; CI runs the small budget).
SCALE = float(os.environ.get("BAD_INPUT_SCALE", "1"))


def budget(n: int) -> int:
    return max(1, int(n * SCALE))


PROPERTY = settings(max_examples=budget(40), deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])

#: Frozen dataclasses that are results (computed by the library, never given by a user): not
#: parameters. HandStiffness may hold inf (a singular C_x) by design.
RESULTS = {"HandStiffness": "the output of effective_hand_stiffness",
           "Throw": "the thrower's plan and the measured flight (diagrams.catching.throw_and_catch)",
           "ThrowCatchPlan": "the plans of all phases (diagrams.catching.throw_and_catch)",
           "ArmCatchPlan": "a solved plan of the 7-DoF arm catch (systems.catching.arm_planner)",
           "EstimateErrors": "the estimates of an arm catch trial at the catch time (diagrams.catching.arm_figures)"}

#: The only numbers that may be +inf in a valid object (documented as "inf: no limit").
MAY_BE_INF = {"DribblingControllerParams.max_follow_speed", "ArmParams.torque_limits"}

#: Methods that run simulations or copy: not evaluated by the downstream check.
NOT_DERIVED = {"simulate", "run", "with_", "validate"}


def _discover() -> list:
    found = []
    for pkg in (systems, diagrams):
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            if info.name.endswith("__main__"):
                continue
            module = importlib.import_module(info.name)
            for name, obj in vars(module).items():
                if (inspect.isclass(obj) and dataclasses.is_dataclass(obj) and obj.__module__ == module.__name__
                        and obj.__dataclass_params__.frozen and not name.startswith("_") and name not in RESULTS):
                    found.append(obj)
    return sorted(found, key=lambda c: (c.__module__, c.__name__))


PARAMETER_CLASSES = _discover()


def _examples() -> dict:
    """A valid instance of each parameter class that has no default constructor."""
    from pydrake.trajectories import PiecewisePolynomial

    from diagrams.playground import DribbleSetting
    from systems.catching.joint_path import JointPath, Segment
    from systems.disturbances import AccelerationProfile
    from systems.elastic.arm import ArmParams, hasy_arm_params
    from systems.elastic.esp import ConstantDamping
    from systems.elastic.springs import LinearSpring, ProgressiveSpring
    from systems.sensing.wrench_estimator import HandLoad

    seg = Segment(0.0, 0.5, "quintic", np.zeros((6, 2)))
    return {
        Segment: seg,
        JointPath: JointPath((seg, Segment(0.5, 1.0, "trajectory", PiecewisePolynomial.ZeroOrderHold(
            [0.0, 0.5], np.zeros((2, 2)))))),
        AccelerationProfile: AccelerationProfile(30.0, 5.0, 0.1, (50.0, 90.0), (0.0, 1.0)),
        ArmParams: hasy_arm_params("medium"),
        ConstantDamping: ConstantDamping(D=np.diag([3.0, 1.0]), K_D=np.eye(2)),
        LinearSpring: LinearSpring(100.0),
        ProgressiveSpring: ProgressiveSpring(10.0, 1.0, 0.1),
        HandLoad: HandLoad(1.0, (0.0, 0.0, 0.1), (1e-3, 0.0, 0.0, 0.0, 1e-3, 0.0, 0.0, 0.0, 1e-3)),
        DribbleSetting: DribbleSetting(K_H=200.0, A=0.17, T=0.52, COR=0.9),
    }


EXAMPLES = _examples()


def _base(cls):
    return EXAMPLES[cls] if cls in EXAMPLES else cls()


def test_every_parameter_class_is_found_and_has_a_valid_instance():
    names = {c.__name__ for c in PARAMETER_CLASSES}
    assert len(PARAMETER_CLASSES) >= 40, sorted(names)
    assert {"BallParams", "ArmParams", "CatchSettings", "ImpedanceParams", "Dribble1DofScenario",
            "DemoScenario", "ElasticArmDribbleParams"} <= names
    assert {c.scenario for c in COMMANDS} <= set(PARAMETER_CLASSES)
    for cls in PARAMETER_CLASSES:
        _base(cls)   # a default constructor or an entry of EXAMPLES


# ---- random values ---------------------------------------------------------------------------

JUNK = [None, "abc", "", "1.5", "nan", [], [1.0], {}, {"a": 1}, True, False, (1.0, "x"), [[1.0, 2.0], [3.0]],
        ["1.5", 2.0], [None], float("nan")]
ANY_FLOAT = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
                      st.sampled_from([0.0, -0.0, 1e-300, -1.0, 1e300, 10**30]))


def _near(default) -> st.SearchStrategy:
    """Values around a numeric default (often valid: the interesting side of the property)."""
    d = float(default) if isinstance(default, (int, float)) and math.isfinite(default) else 1.0
    span = 2.0 * abs(d) + 1.0
    return st.one_of(st.floats(-span, span), st.floats(0.0, span), st.just(d))


def _elements(default) -> st.SearchStrategy:
    items = list(np.ravel(np.asarray(default, dtype=object))) if isinstance(default, (tuple, list, np.ndarray)) else []
    if items and all(isinstance(e, (int, float, np.floating, np.integer)) and not isinstance(e, bool) for e in items):
        return st.one_of(ANY_FLOAT, *(_near(e) for e in items[:3]), st.sampled_from(JUNK))
    if items:
        return st.one_of(st.sampled_from(items), st.sampled_from(JUNK))
    return st.one_of(ANY_FLOAT, _near(1.0), st.sampled_from(JUNK))


def values_for(tp, default) -> st.SearchStrategy:
    """Random values for a field annotated ``tp`` whose default is ``default``."""
    junk = st.sampled_from(JUNK)
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return st.one_of(st.none(), *(values_for(a, default) for a in args))
    origin = typing.get_origin(tp)
    if tp is float:
        return st.one_of(ANY_FLOAT, _near(default), junk)
    if tp is int:
        return st.one_of(st.integers(-10**6, 10**6), st.integers(0, 5), st.sampled_from([1.5, 3.0, 10**30, -1]), junk)
    if tp is bool:
        return st.one_of(st.booleans(), st.sampled_from([0, 1, "yes", "false", None, 2.0]))
    if tp is str:
        return st.one_of(st.text(max_size=8), st.just(default), junk, ANY_FLOAT)
    if dataclasses.is_dataclass(tp):
        others = [_base(c) for c in PARAMETER_CLASSES[:5] if c is not tp]
        return st.one_of(junk, st.just(default), ANY_FLOAT, st.sampled_from(others))
    if tp is tuple or origin is tuple or tp is object or tp is np.ndarray:
        el = _elements(default)
        n = len(default) if isinstance(default, (tuple, list, np.ndarray)) else 1
        same_length = st.lists(el, min_size=n, max_size=n)
        return st.one_of(st.lists(el, max_size=7), st.lists(el, max_size=7).map(tuple), same_length.map(tuple),
                         same_length, junk, ANY_FLOAT, st.lists(st.lists(el, max_size=3), max_size=3),
                         st.lists(st.one_of(ANY_FLOAT, _near(1.0)), min_size=n, max_size=n).map(np.array))
    return st.one_of(junk, ANY_FLOAT)


# ---- what a valid object is ------------------------------------------------------------------

def _resolve(tp):
    """X of Optional[X]; a union of several kinds (``float | tuple[float, ...]``) stays a union."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return args[0] if len(args) == 1 else tp
    return tp


def assert_finite(value, where: str):
    """Every number in ``value`` (scalars, arrays, sequences, mappings, dataclasses) is finite
    (+inf only where ``MAY_BE_INF`` allows it); strings, booleans and None pass."""
    if value is None or isinstance(value, (str, bool, np.bool_)):
        return
    if isinstance(value, (int, float, np.integer, np.floating)):
        assert math.isfinite(value) or (value == math.inf and where in MAY_BE_INF), f"{where} = {value!r}"
    elif isinstance(value, np.ndarray):
        if value.dtype.kind in "iuf":
            ok = np.isfinite(value) | ((value == np.inf) & (where in MAY_BE_INF))
            assert ok.all(), f"{where} = {value!r}"
    elif isinstance(value, (tuple, list)):
        for i, v in enumerate(value):
            assert_finite(v, where)
    elif isinstance(value, dict):
        for k, v in value.items():
            assert_finite(v, f"{where}[{k!r}]")
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            assert_finite(getattr(value, f.name), f"{type(value).__name__}.{f.name}")


def assert_valid(obj):
    """``obj`` holds what its annotations say, normalised (tuples, not lists; floats, not
    strings), with finite numbers, and everything it derives is finite too."""
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value, tp, name = getattr(obj, f.name), _resolve(hints[f.name]), f"{type(obj).__name__}.{f.name}"
        if value is None and tp is not hints[f.name]:
            continue   # Optional, None
        origin = typing.get_origin(tp)
        if tp is float:
            assert isinstance(value, float), (name, value)
        elif tp is int:
            assert isinstance(value, int) and not isinstance(value, bool), (name, value)
        elif tp is bool:
            assert isinstance(value, bool), (name, value)
        elif tp is str:
            assert isinstance(value, str), (name, value)
        elif dataclasses.is_dataclass(tp):
            assert isinstance(value, tp), (name, value)
            assert_valid(value)
        elif tp is tuple or origin is tuple:
            assert isinstance(value, tuple), (name, value)
            for v in value:
                if dataclasses.is_dataclass(v):
                    assert_valid(v)
        assert_finite(value, name)
    for name, member in inspect.getmembers(type(obj)):
        if name.startswith("_") or name in NOT_DERIVED:
            continue
        if isinstance(inspect.getattr_static(type(obj), name), property):
            assert_finite(getattr(obj, name), f"{type(obj).__name__}.{name}")
        elif inspect.isfunction(member):
            params = list(inspect.signature(member).parameters.values())[1:]
            if all(p.default is not p.empty or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in params):
                assert_finite(getattr(obj, name)(), f"{type(obj).__name__}.{name}()")


# ---- 1. every parameter dataclass, one field at a time ---------------------------------------

@pytest.mark.parametrize("cls", PARAMETER_CLASSES, ids=lambda c: c.__name__)
def test_random_field_values_build_a_valid_object_or_name_the_field(cls):
    base = _base(cls)
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init]

    @PROPERTY
    @given(st.data())
    def check(data):
        name = data.draw(st.sampled_from(names))
        value = data.draw(values_for(hints[name], getattr(base, name)))
        try:
            obj = dataclasses.replace(base, **{name: value})
        except ValueError as e:
            assert name in str(e), f"{cls.__name__}.{name} = {value!r}: the error does not name the field: {e}"
            return
        assert_valid(obj)

    check()


# ---- 2. the scenario loader: random YAML documents -------------------------------------------

def _leaf_paths(cls, prefix=()) -> list:
    """(path tuple, annotation, is a group) of every field, nested groups included."""
    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = _resolve(hints[f.name])
        path = prefix + (f.name,)
        out.append((path, hints[f.name], dataclasses.is_dataclass(tp)))
        if dataclasses.is_dataclass(tp):
            out += _leaf_paths(tp, path)
    return out


def _get(obj, path):
    for k in path:
        obj = getattr(obj, k) if obj is not None else None
    return obj


def _plain(value):
    """A Python value as plain YAML data (tuples as lists, numpy scalars as Python numbers)."""
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    return value


YAML_SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                         st.floats(allow_nan=True, allow_infinity=True),
                         st.text(alphabet="abcxyz019.-+e_ ", max_size=6),
                         st.sampled_from(["1e3", "nan", "inf", "-inf", "true", "1_000", "0x1f", "2020-01-01"]))
YAML_VALUES = st.recursive(YAML_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(alphabet="abcK_H", min_size=1, max_size=4), inner,
                                                 max_size=3)), max_leaves=6)


def _yaml_value_for(tp, default) -> st.SearchStrategy:
    """Random YAML data for a field: near-valid values of its kind, and anything."""
    tp = _resolve(tp)
    origin = typing.get_origin(tp)
    if tp is float or tp is int:
        near = _near(default)
        return st.one_of(near, near.map(lambda x: int(x)) if tp is int else near, YAML_VALUES)
    if tp is tuple or origin is tuple:
        items = list(default) if isinstance(default, tuple) else []
        if items and all(isinstance(e, (int, float)) and not isinstance(e, bool) for e in items):
            el = st.one_of(*(_near(e) for e in items[:3]))
            return st.one_of(st.lists(el, min_size=len(items), max_size=len(items)), st.lists(el, max_size=6),
                             YAML_VALUES)
        return st.one_of(st.lists(st.sampled_from(items), max_size=4) if items else st.just([]), YAML_VALUES)
    if tp is bool:
        return st.one_of(st.booleans(), YAML_VALUES)
    if tp is str:
        return st.one_of(st.just(default), YAML_VALUES)
    return YAML_VALUES


def _nest(path, leaf) -> dict:
    doc = leaf
    for k in reversed(path):
        doc = {k: doc}
    return doc


def _set_in(doc: dict, path, leaf) -> dict:
    d = doc
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = leaf
    return doc


def _names_the_path(message: str, path) -> bool:
    """The message gives the dotted path, or the parent's dotted path and the leaf's name."""
    dotted, parent, leaf = ".".join(path), ".".join(path[:-1]), path[-1]
    return dotted in message or ((not parent or parent in message) and leaf in message)


@st.composite
def _mutated_document(draw, cls):
    """(YAML text, dotted path that must be named if it fails) of a random change to the scenario."""
    default = cls()
    paths = _leaf_paths(cls)
    path, tp, group = draw(st.sampled_from(paths))
    kind = draw(st.sampled_from(["value", "value", "value", "typo", "extra"]))
    full = draw(st.booleans()) and all(_get(default, path[:i]) is not None for i in range(1, len(path)))
    if kind == "value":
        leaf = draw(YAML_VALUES if group else _yaml_value_for(tp, _get(default, path)))
        named = path
        doc = _set_in(_plain(default), path, leaf) if full else _nest(path, leaf)
    else:
        parent = path[:-1]
        typo = draw(st.sampled_from([path[-1] + "x", path[-1].upper() + "_", "x" + path[-1][1:], "unknown"]))
        if typo in [f.name for f in dataclasses.fields(_resolve(_get_type(cls, parent)))]:
            typo = typo + "_z"
        value = _plain(_get(default, path))
        named = parent + (typo,)
        if full:
            doc = _plain(default)
            where = doc
            for k in parent:
                where = where[k]
            if kind == "typo":
                del where[path[-1]]
            where[typo] = value
        else:
            doc = _nest(named, value)
    flow = draw(st.booleans())
    return yaml.safe_dump(doc, default_flow_style=flow, sort_keys=False), named


def _get_type(cls, path):
    for k in path:
        cls = _resolve(typing.get_type_hints(cls)[k])
    return cls


def _load_text(cls, text, tmp_path):
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    return load_scenario(cls, path), path


@pytest.mark.parametrize("cmd", COMMANDS, ids=[c.name for c in COMMANDS])
def test_random_yaml_builds_a_valid_scenario_or_names_the_field(cmd, tmp_path):
    @settings(PROPERTY, max_examples=budget(25))
    @given(_mutated_document(cmd.scenario))
    def check(case):
        text, named = case
        try:
            scenario, path = _load_text(cmd.scenario, text, tmp_path)
        except ScenarioError as e:
            message = str(e)
            assert "\n" not in message and message.startswith("--scenario "), message
            assert _names_the_path(message, named), f"{'.'.join(named)} not named in: {message}\n{text}"
            return
        assert_valid(scenario)
        path.write_text(dump_scenario(scenario))       # what is valid survives the round trip
        assert load_scenario(cmd.scenario, path) == scenario

    check()


YAML_TOKENS = st.sampled_from(["[", "]", "{", "}", ":", ": ", ",", "-", "- ", "#", "&a", "*a", "!", "!!str ", "|",
                               ">", "'", '"', "%", "@", "`", "\t", "\n", "  ", "duration", "ball", "K_H", "seed",
                               "1.5", "-2", "abc", ".nan", "null", "~", "true", "\\", "\x00", "\u00e9"])


@pytest.mark.parametrize("cmd", [c for c in COMMANDS if c.name in ("dribble-1dof", "dribble-arm", "catch-plan")],
                         ids=lambda c: c.name)
def test_random_text_is_a_scenario_or_one_line_naming_the_file(cmd, tmp_path):
    """Syntax fuzz: random fragments of YAML, also spliced into the shipped file."""
    shipped = dump_scenario(cmd.scenario())

    @settings(PROPERTY, max_examples=budget(30))
    @given(st.lists(YAML_TOKENS, max_size=12).map("".join), st.integers(0, len(shipped)), st.booleans())
    def check(fragment, at, splice):
        text = shipped[:at] + fragment + shipped[at:] if splice else fragment
        try:
            scenario, _ = _load_text(cmd.scenario, text, tmp_path)
        except ScenarioError as e:
            assert "\n" not in str(e) and str(e).startswith("--scenario "), str(e)
            return
        assert_valid(scenario)

    check()


# ---- 3. the CLI's --set ----------------------------------------------------------------------

def _flow(value) -> str:
    """``value`` as one line of YAML (what a user types after ``=``)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10**6).strip()
    return text[: -len("...")].strip() if text.endswith("...") else text


@st.composite
def _override(draw, cls):
    default = cls()
    path, tp, group = draw(st.sampled_from(_leaf_paths(cls)))
    how = draw(st.sampled_from(["value", "value", "text", "typo"]))
    if how == "typo":
        path = path[:-1] + (path[-1] + "x",)
        raw = "1"
    elif how == "text":
        raw = draw(st.text(alphabet="[]{}:,-#'\" abc019.e\\", max_size=10))
    else:
        raw = _flow(draw(YAML_VALUES if group else _yaml_value_for(tp, _get(default, path))))
    return path, raw


@pytest.mark.parametrize("cmd", COMMANDS, ids=[c.name for c in COMMANDS])
def test_random_set_builds_a_valid_scenario_or_exits_2_naming_the_path(cmd, tmp_path):
    @settings(PROPERTY, max_examples=budget(20))
    @given(_override(cmd.scenario))
    def check(case):
        path, raw = case
        item = f"{'.'.join(path)}={raw}"
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = main(["scenario", cmd.name, "--set", item])
            except SystemExit as e:
                status = e.code
        if status == 0:
            (tmp_path / "printed.yaml").write_text(out.getvalue())
            scenario = load_scenario(cmd.scenario, tmp_path / "printed.yaml")
            assert_valid(scenario)
            return
        message = err.getvalue()
        assert status == 2 and message.count("\n") == 1 and "Traceback" not in message, message
        label = f"--set {item}: "
        assert label in message, message
        rest = message.split(label, 1)[1]
        assert _names_the_path(rest, path), f"{'.'.join(path)} not named in: {message}"

    check()
