"""State lives in the Context: no result of a LeafSystem depends on the order of calls.

1. ``EspController``: the stiffness setting is read from the input in every callback (discrete and
   continuous), and ``compute`` is pure (its springs come from its ``sigma`` argument).
2. Every LeafSystem of the project (the cases of ``tests/_system_cases.py``): two contexts A and B
   with different inputs and states, evaluated on one system instance interleaved (A, B, A, B, ...
   item by item, then A again from a clone made before any evaluation), give bitwise the results
   of A evaluated alone on a fresh instance: every output port, the time derivatives, the periodic
   discrete update, every periodic unrestricted update, every witness value, and a 3 ms
   simulation. The instance's attributes are the same objects before and after (no callback
   rebinds or grows anything on ``self``).
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from systems.catching.ballistic3d import MEASUREMENT3D_SIZE, pack_measurement
from systems.catching.planner import plan_following_motion
from systems.catching.settings import CatchSettings
from systems.common.poses import pose_vector
from systems.common.simulation import make_simulator
from systems.elastic.arm import ElasticJointArm, hasy_arm_params, hasy_springs
from systems.elastic.esp import PAPER_K_P, EspController
from tests._system_cases import FACTORIES

# ---- 1. EspController ---------------------------------------------------------------------

Q = np.array([0.1, 0.5, 0.0, 1.2, 0.0])


def _esp_inputs(offset: float = 0.0):
    """(q, qdot, theta, thetadot, desired (5, 5)) of a tracking state with spring deflections."""
    q = Q + offset
    des = np.zeros((5, 5))
    des[0], des[1] = q + 0.01, 0.2
    return q, np.full(5, 0.1), q + np.array([0.05, 0.08, 0.03, 0.06, 0.04]), np.full(5, -0.05), des


def _esp(period: float):
    arm = ElasticJointArm(hasy_arm_params(), spring_family=hasy_springs)
    return EspController(arm, "esp+", K_P=PAPER_K_P, derivatives="stencil", period=period, stiffness_input=True)


def _fixed_context(esp, args, sigma):
    ctx = esp.CreateDefaultContext()
    q, qd, th, thd, des = args
    esp.GetInputPort("link_state").FixValue(ctx, np.concatenate([q, qd]))
    esp.GetInputPort("motor_state").FixValue(ctx, np.concatenate([th, thd]))
    esp.GetInputPort("desired_trajectory").FixValue(ctx, des.ravel())
    esp.GetInputPort("stiffness_setting").FixValue(ctx, [sigma])
    return ctx


def _tick(esp, ctx):
    return esp.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).CopyToVector()


def test_esp_update_on_one_context_leaves_compute_and_other_contexts_alone():
    """After an update on context A at sigma = 10, ``compute`` at sigma = 0 and an update on
    context B at sigma = 0 give bitwise the torques of a fresh controller (the old update stored
    the springs of A's setting on the controller: ``compute`` then returned A's law)."""
    args_a, args_b = _esp_inputs(), _esp_inputs(0.02)
    fresh = _esp(1e-3)
    u_b_fresh = _tick(fresh, _fixed_context(fresh, args_b, 0.0))
    u_compute_fresh = _esp(1e-3).compute(*args_b, sigma=0.0).u

    esp = _esp(1e-3)
    ctx_a, ctx_b = _fixed_context(esp, args_a, 10.0), _fixed_context(esp, args_b, 0.0)
    _tick(esp, ctx_a)
    np.testing.assert_array_equal(esp.compute(*args_b, sigma=0.0).u, u_compute_fresh)
    np.testing.assert_array_equal(_tick(esp, ctx_b), u_b_fresh)
    np.testing.assert_array_equal(u_compute_fresh, u_b_fresh)     # the update is compute at the input's sigma
    # the check is sensitive: the two settings' laws differ by far more than round-off
    assert np.max(np.abs(esp.compute(*args_b, sigma=10.0).u - u_b_fresh)) > 1.0


def test_esp_continuous_mode_reads_the_stiffness_setting():
    """``period=0``: u differs between sigma = 0 and 10 and is bitwise the discrete law's first
    tick (cold start of (38)) for the same inputs (the old continuous mode never read the input)."""
    args = _esp_inputs()
    cont = _esp(0.0)
    u = {}
    for sigma in (0.0, 10.0):
        ctx = _fixed_context(cont, args, sigma)
        u[sigma] = cont.get_output_port().Eval(ctx).copy()
        disc = _esp(1e-3)
        np.testing.assert_array_equal(u[sigma], _tick(disc, _fixed_context(disc, args, sigma)))
        np.testing.assert_array_equal(u[sigma], cont.compute(*args, sigma=sigma).u)
    assert np.max(np.abs(u[0.0] - u[10.0])) > 1.0


def test_esp_springs_at_needs_the_setting_where_the_input_exists():
    esp = _esp(1e-3)
    with pytest.raises(ValueError, match="sigma"):
        esp.springs_at(None)
    assert esp.springs_at(3.0) is esp.springs_at(3.0)      # one immutable set per setting
    with pytest.raises(AttributeError, match="immutable"):
        esp.springs_at(3.0).n = 4
    with pytest.raises(ValueError, match="read-only"):
        esp.springs_at(3.0)._k0[0] = 1.0


# ---- 2. every LeafSystem ------------------------------------------------------------------

@contextlib.contextmanager
def _recording():
    """Record, per system built inside, its witness calcs and periodic unrestricted-update
    handlers (pydrake exposes neither for evaluation)."""
    rec = {"witness": [], "unrestricted": []}
    make_w, declare_u = LeafSystem.MakeWitnessFunction, LeafSystem.DeclarePeriodicUnrestrictedUpdateEvent

    def make_witness(self, name, direction, calc, *args):
        rec["witness"].append((name, calc))
        return make_w(self, name, direction, calc, *args)

    def declare_unrestricted(self, period, offset, update):
        rec["unrestricted"].append((period, offset, update))
        return declare_u(self, period, offset, update)

    LeafSystem.MakeWitnessFunction = make_witness
    LeafSystem.DeclarePeriodicUnrestrictedUpdateEvent = declare_unrestricted
    try:
        yield rec
    finally:
        LeafSystem.MakeWitnessFunction = make_w
        LeafSystem.DeclarePeriodicUnrestrictedUpdateEvent = declare_u


def _build(name):
    with _recording() as rec:
        system = FACTORIES[name]()
    return system, rec


def freeze(v):
    """A value as nested tuples that compare equal exactly when the values are bitwise equal."""
    if isinstance(v, np.ndarray):
        if v.dtype == object:
            return ("objects", v.shape, tuple(freeze(x) for x in v.ravel()))
        return ("array", v.dtype.str, v.shape, v.tobytes())
    if v is None or isinstance(v, (str, bytes, bool, np.bool_)):
        return v
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v).hex()
    if isinstance(v, dict):
        return ("dict", tuple((k, freeze(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return (type(v).__name__, tuple(freeze(x) for x in v))
    if dataclasses.is_dataclass(v):
        return (type(v).__name__, tuple((f.name, freeze(getattr(v, f.name))) for f in dataclasses.fields(v)))
    if isinstance(v, PiecewisePolynomial):
        t = np.array(v.get_segment_times())
        s = np.concatenate([t, 0.5 * (t[1:] + t[:-1])]) if t.size else t
        return ("PiecewisePolynomial", v.rows(), v.cols(), freeze(t), tuple(freeze(v.value(x)) for x in s))
    if isinstance(v, RigidTransform):
        return freeze(v.GetAsMatrix34())
    if isinstance(v, SpatialForce):
        return freeze(v.get_coeffs())
    if isinstance(v, ExternallyAppliedSpatialForce):
        return ("EASF", int(v.body_index), freeze(np.asarray(v.p_BoBq_B)), freeze(v.F_Bq_W.get_coeffs()))
    if isinstance(v, BasicVector):
        return freeze(v.CopyToVector())
    if hasattr(v, "__dict__"):
        return (type(v).__name__, freeze(dict(vars(v))))
    raise TypeError(f"cannot freeze {type(v).__name__}")


def _state_of(context):
    xc = context.get_continuous_state_vector().CopyToVector()
    xd = tuple(context.get_discrete_state(i).CopyToVector() for i in range(context.num_discrete_state_groups()))
    xa = tuple(context.get_abstract_state(i).get_value() for i in range(context.num_abstract_states()))
    return freeze((xc, xd, xa))


def _items(system, rec):
    """The evaluations compared: (label, function of a context)."""
    items = [(f"output {system.get_output_port(i).get_name()}",
              functools.partial(lambda c, i: system.get_output_port(i).Eval(c), i=i))
             for i in range(system.num_output_ports())]
    ctx0 = system.CreateDefaultContext()
    if ctx0.num_continuous_states():
        items.append(("time derivatives", lambda c: system.EvalTimeDerivatives(c).CopyToVector()))
    if system.GetUniquePeriodicDiscreteUpdateAttribute() is not None:
        items.append(("periodic discrete update", lambda c: tuple(
            g.CopyToVector() for g in (system.EvalUniquePeriodicDiscreteUpdate(c).get_vector(i)
                                       for i in range(ctx0.num_discrete_state_groups())))))
    for k, (_, _, update) in enumerate(rec["unrestricted"]):
        def unrestricted(c, update=update):
            scratch = c.Clone()           # the update writes a copy of the state, as the simulator's
            update(c, scratch.get_mutable_state())
            return _state_of(scratch)
        items.append((f"periodic unrestricted update {k}", unrestricted))
    for name, calc in rec["witness"]:
        items.append((f"witness {name}", calc))
    items.append(("witness functions active", lambda c: len(system.GetWitnessFunctions(c))))
    return items


def _input_value(system, port, variant: int, rng):
    """A sensible value for an input port (variant 0 for A, 1 for B)."""
    name, size = port.get_name(), port.size()
    if name == "body_poses":
        return [RigidTransform(RollPitchYaw(*rng.uniform(-1, 1, 3)), rng.uniform(-0.5, 0.5, 3)) for _ in range(10)]
    if name == "reaction_forces":
        return [SpatialForce(rng.uniform(-1, 1, 3), rng.uniform(-20, 20, 3)) for _ in range(9)]
    if name in ("hand_pose", "desired_pose"):
        return pose_vector(rng.uniform(-0.3, 0.3, 3) + [0.4, 0.0, 0.8],
                           RotationMatrix(RollPitchYaw(*rng.uniform(-0.5, 0.5, 3))).matrix())
    if name == "stiffness_setting":
        return [2.0 + 6.0 * variant]
    if name == "estimate_valid":
        return [1.0]
    if name == "measurement" and size == MEASUREMENT3D_SIZE:    # a stereo detection near the catch
        return pack_measurement(0.02 + 0.01 * variant, [0.5, 0.0, 1.2] + rng.uniform(-0.1, 0.1, 3),
                                np.diag([4e-6, 2e-7, 2e-7]), True)
    if name == "ball_state":                                     # a ball in the stereo rig's view
        return np.concatenate([[0.5, 0.0, 1.2] + rng.uniform(-0.2, 0.2, 3), rng.uniform(-4, 4, 3)])
    if name == "measurement":
        return [-0.3 + 0.01 * variant, 0.1 + rng.uniform(-0.1, 0.1), 0.3 + rng.uniform(-0.1, 0.1), 1.0]
    if name == "release_estimate":
        return np.asarray(CatchSettings().release(), float) + (0.0 if variant == 0 else 5e-7)
    if name == "gamma":
        return [30.0 + 10.0 * variant]
    if name == "relative_state":
        return [0.01, -0.5 + variant]
    return rng.uniform(-0.3, 0.3, size)


def _esp_like_inputs(system, ctx, variant, rng):
    """Inputs of the elastic-arm controllers: a tracking state with small spring deflections."""
    n = system.n
    q = rng.uniform(-0.3, 0.3, n) + (Q if n == 5 else 0.0)
    values = {"link_state": np.concatenate([q, rng.uniform(-0.2, 0.2, n)]),
              "motor_state": np.concatenate([q + rng.uniform(0.0, 0.05, n), rng.uniform(-0.2, 0.2, n)]),
              "desired_trajectory": np.concatenate([q + 0.01, rng.uniform(-0.2, 0.2, 4 * n)]),
              "external_torque": rng.uniform(-1.0, 1.0, n)}
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        if port.get_name() in values:
            port.FixValue(ctx, values[port.get_name()])


@functools.cache
def _example3_plan():
    return plan_following_motion()


def _set_state(name, system, ctx, variant, rng):
    """Different states for A and B: a generic perturbation, or a meaningful state where the
    system has one."""
    if name in ("Ball6D", "ArmBall6D"):
        r = system.params.r_B
        position = [0.1, 0.2, r - 0.002] if variant == 0 else [0.0, 0.05, 0.5]
        system.set_ball_state(ctx, position, rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3),
                              RollPitchYaw(*rng.uniform(-1, 1, 3)).ToQuaternion().wxyz())
        return
    if name == "CatchPlanner":
        plan = _example3_plan()
        est = np.asarray(CatchSettings().release(), float)
        ctx.SetAbstractState(0, {"estimate": est, "plan": plan, "plans": 1 + 2 * variant})
        return
    if name == "BallCamera":
        ctx.SetAbstractState(0, ((-0.005, 0.1, 0.2, 1.0),) if variant == 0 else ())
        return
    if name == "StereoBallCamera":
        image = tuple(pack_measurement(-0.005, [0.5, 0.0, 1.2], 1e-6 * np.eye(3), True))
        ctx.SetAbstractState(0, (image,) if variant == 0 else ())
        return
    if name == "BallisticEstimator3D" and variant == 1:     # B: after the fix (A: buffering)
        x = ctx.get_discrete_state_vector().CopyToVector()
        for k in range(4):
            t = 0.005 * k
            x = system.add_measurement(x, t, [0.5 - 3.0 * t, 0.0, 1.2 + 2.0 * t - 4.905 * t * t], 1e-6 * np.eye(3))
        ctx.SetDiscreteState(x)
        return
    if name == "OnlineCatchPlanner":
        st = dict(ctx.get_abstract_state(0).get_value())
        if variant:
            st.update(last_attempt=-0.5, estimate=np.asarray(CatchSettings().release(), float))
        ctx.SetAbstractState(0, st)
    if name == "EspController" and variant == 0:      # A: warm start of (38) from a cold tick; B: cold
        ctx.SetDiscreteState(1, system.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(1).CopyToVector())
        return
    if ctx.num_continuous_states():
        x = ctx.get_continuous_state_vector().CopyToVector()
        ctx.SetContinuousState(x + rng.normal(0.0, 0.01, x.size) * (1.0 + np.abs(x)))
    for i in range(ctx.num_discrete_state_groups()):
        x = ctx.get_discrete_state(i).CopyToVector()
        finite = np.isfinite(x)
        x[finite] += rng.normal(0.0, 0.01, finite.sum()) * (1.0 + np.abs(x[finite]))
        ctx.SetDiscreteState(i, x)


def _context(name, system, variant):
    rng = np.random.default_rng([sorted(FACTORIES).index(name), variant])
    ctx = system.CreateDefaultContext()
    ctx.SetTime(1e-3 * variant)
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        value = _input_value(system, port, variant, rng)
        if isinstance(value, list) and value and not isinstance(value[0], float):
            port.FixValue(ctx, AbstractValue.Make(value))
        else:
            port.FixValue(ctx, np.asarray(value, float))
    if name in ("EspController", "PDPlus", "TomeiMotorPD"):
        _esp_like_inputs(system, ctx, variant, rng)
    _set_state(name, system, ctx, variant, rng)
    return ctx


def _simulate(system, ctx, duration=3e-3):
    sim = make_simulator(system, context=ctx, accuracy=1e-6)
    sim.AdvanceTo(duration)
    return _state_of(sim.get_context())


def _attributes(obj, depth: int = 1) -> dict:
    """Identity of every attribute of ``obj`` (and of the project's own objects it holds), with
    the contents of its arrays and containers: what a callback that rebinds or grows state on
    ``self`` would change."""
    out = {}
    for k, v in vars(obj).items():
        entry = [id(v)]
        if isinstance(v, (np.ndarray, ExternallyAppliedSpatialForce, SpatialForce, RigidTransform, BasicVector)):
            entry.append(freeze(v))          # values refilled in place show up here
        elif isinstance(v, (dict, list, set)):
            entry.append(tuple(sorted(map(id, v.items() if isinstance(v, dict) else v))) if isinstance(v, set)
                         else tuple((id(a), id(b)) for a, b in v.items()) if isinstance(v, dict)
                         else tuple(map(id, v)))
        elif depth and type(v).__module__.startswith("systems.") and hasattr(v, "__dict__"):
            entry.append(_attributes(v, depth - 1))
        out[k] = entry
    return out


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_results_do_not_depend_on_other_contexts(name):
    fresh, fresh_rec = _build(name)
    expected = [(label, freeze(f(_context(name, fresh, 0)))) for label, f in _items(fresh, fresh_rec)]
    expected_sim = _simulate(fresh, _context(name, fresh, 0))

    system, rec = _build(name)
    before = _attributes(system)
    a, b = _context(name, system, 0), _context(name, system, 1)
    a_later = a.Clone()                  # before any evaluation: nothing cached in it
    items = _items(system, rec)
    got_a, got_b = [], []
    for label, f in items:               # A, B, A, B, ... item by item
        got_a.append((label, freeze(f(a))))
        got_b.append((label, freeze(f(b))))
    assert got_a == expected
    assert [(label, freeze(f(a_later))) for label, f in items] == expected
    assert got_b != expected, "A and B must differ, else the test shows nothing"
    sims = [_simulate(system, c) for c in (_context(name, system, 0), _context(name, system, 1),
                                           _context(name, system, 0))]
    assert sims[0] == expected_sim and sims[2] == expected_sim
    assert _attributes(system) == before
