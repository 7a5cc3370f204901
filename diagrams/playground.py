"""Live playground: ``python -m diagrams play NAME`` (or ``play(NAME)`` in a notebook) runs a
diagram at real time in Meshcat, with sliders and buttons that act while it runs.

``NAME`` is one of ``PLAYGROUNDS``:

* ``dribble-1dof``: the Fig. 20 diagram (exact ball, hand, force-only observer). Sliders: the
  hand stiffness K_H, the hand amplitude A and period T, the floor COR. The multiplier |lambda|
  of the slider setting (the exact period map, ``systems.dribbling.cycle.poincare_eigenvalues``)
  is shown live in the read-out slider "|lambda|" (-1: no dribbling orbit) and by a lamp (green:
  stable, red: unstable or no orbit, grey: being computed). A "New ball" button throws a new
  ball into the hand.
* ``dribble-elastic-arm``: the HASy-like arm under ESP+ dribbling with its fingers
  (``diagrams.dribbling.elastic_arm``). Sliders: the stiffness setting sigma and the horizontal
  set-point (phi_des, d_des) of the dribbling controller; read-outs: sigma in effect and the
  hand's vertical stiffness K_eff.
* ``catch``: the online catching trial (camera -> estimator -> re-planning,
  ``diagrams.catching.online``). Sliders: throw speed and angle, camera noise; a "Throw" button
  throws (the first throw starts by itself).

Every playground has a "Stop" button (key Escape); ``duration`` ends it after that many
seconds of its clock (simulated time; for ``catch`` also the time waiting for a throw, counted
at the real-time rate); ``record`` saves a self-contained HTML replay (Meshcat's recording and
``StaticHtml``). With no browser connected it runs all the same.

How the sliders reach the systems (never by editing a system's attributes):

* the elastic arm: through input ports. ``build_elastic_arm_dribbling(inputs=True)`` exports
  ``stiffness_setting`` (into the variable springs and ESP+ through the adjusters' first-order
  lag ``VSA_LAG``) and ``setpoint`` (into the dribbling controller); the playground fixes them
  (``FixValue``) between its steps.
* the 1-DoF dribbler: by re-initialising between hand cycles. Its ball is the exact closed-form
  flow for a known hand trajectory (``ExactBall1D``): K_H, COR, A and T are the constants of that
  flow (and of the observer's model), not inputs, and the stability multiplier is a property of
  a whole cycle. A new setting therefore takes effect at the next cycle boundary of the hand
  (t* = 0, the hand at z0 rising, where its position is continuous whatever A and T): the
  playground builds the diagram for the new setting, copies the ball's and the observer's
  discrete state into the new context at the same time and continues. With an unchanged setting
  the motion is the one of the uninterrupted run (``tests/test_playground.py``).
* the catcher: each throw is a new trial (its own diagram and context, like one Monte-Carlo
  trial); the camera noise is the camera's and estimator's parameter of that trial; the throw
  speed and angle are set into the plant's state 10 ms after the release (``set_throw``), where
  the Monte-Carlo route applies its spread. Values are taken when a throw starts.

Controls are read between simulator steps (once per drawn frame), never inside a system: no
system reads Meshcat.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Rgba, Role, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import SimulatorStatus
from pydrake.systems.framework import DiagramBuilder

from systems.common.simulation import make_simulator
from systems.common.validation import check_fields, require_positive, require_range
from systems.dribbling.ball1d import BallParams
from systems.dribbling.hand import HandParams

if TYPE_CHECKING:
    from diagrams.catching.online import OnlineTrial
    from diagrams.dribbling.elastic_arm import DribbleElasticArmScenario
    from diagrams.dribbling.one_dof import Dribble1DofScenario

_log = logging.getLogger(__name__)

#: The names ``play`` accepts.
PLAYGROUNDS = ("dribble-1dof", "dribble-elastic-arm", "catch")
STOP_BUTTON = "Stop"
#: The elastic arm's link plan is made for this long when no ``duration`` is given [s]; the
#: playground ends there.
ARM_HORIZON = 600.0


@dataclass
class PlayResult:
    """What a playground run did: ``name``; ``simulated`` (its clock at the end [s]);
    ``wall_time`` [s]; ``realtime_factor`` (simulated / wall time); ``ended_by`` ("stop button",
    "duration", "plan horizon" or a failure name such as "ball_lost" / "controller");
    ``reason`` (the failure's detail, else None); ``record`` (the replay's path or None);
    ``url`` (Meshcat's address); ``summary`` (per playground: cycles, throws ...)."""

    name: str
    simulated: float
    wall_time: float
    realtime_factor: float
    ended_by: str
    reason: str | None = None
    record: Path | None = None
    url: str = ""
    summary: dict[str, Any] = field(default_factory=dict)


class Playground:
    """A diagram run frame by frame in Meshcat with controls (the module docstring). Subclasses
    set ``name`` and ``fps`` and implement ``_advance(until)`` (simulate one frame, at most to
    ``until``, and draw it) and ``summary()``. ``time`` is the playground's clock [s];
    ``failure``/``reason`` end a run (``run_playground``)."""

    name = ""
    fps = 30.0

    def __init__(self, meshcat: Meshcat, *, realtime_rate: float = 1.0):
        if not isinstance(meshcat, Meshcat):
            raise ValueError(f"meshcat must be a pydrake Meshcat, got {type(meshcat).__name__}")
        self.realtime_rate = require_range("realtime_rate", realtime_rate, 0.0, None)
        self.meshcat = meshcat
        self.recording = False
        self.failure: str | None = None
        self.reason: str | None = None
        meshcat.Delete()
        meshcat.DeleteAddedControls()
        meshcat.AddButton(STOP_BUTTON, "Escape")

    @property
    def time(self) -> float:
        raise NotImplementedError

    def step(self, until: float = math.inf) -> None:
        """Simulate and draw one frame (1 / ``fps`` s of the clock), at most up to ``until``."""
        self._advance(float(until))

    def advance_to(self, t: float) -> None:
        """Step until the clock reaches ``t`` (or the run fails)."""
        while self.time < t - 1e-9 and self.failure is None:
            self.step(t)

    def stop_requested(self) -> bool:
        """The stop button was clicked."""
        return self.meshcat.GetButtonClicks(STOP_BUTTON) > 0

    def _record_time(self, t: float) -> float | None:
        """``time_in_recording`` for Meshcat calls while recording, else None: the clock, nudged
        into its frame (Meshcat files a time under floor(t fps), and k / fps may fall below k)."""
        return (round(float(t) * self.fps) + 1e-6) / self.fps if self.recording else None

    def summary(self) -> dict[str, Any]:
        """What the run did, per playground (``PlayResult.summary``)."""
        return {}

    def close(self) -> None:
        """Release what the playground holds besides Meshcat (threads)."""

    def _advance(self, until: float) -> None:
        raise NotImplementedError


def _sleep_frame(rate: float, dt: float) -> None:
    if rate > 0.0:
        time.sleep(dt / rate)


# ---- dribble-1dof ----------------------------------------------------------------------------

@dataclass(frozen=True)
class DribbleSetting:
    """One setting of the 1-DoF dribbler: hand stiffness ``K_H`` [N/m], hand amplitude ``A``
    [m] and period ``T`` [s] of (22), floor coefficient of restitution ``COR``."""

    K_H: float
    A: float
    T: float
    COR: float

    def __post_init__(self) -> None:
        check_fields(self)
        require_positive("DribbleSetting.K_H", self.K_H)
        require_positive("DribbleSetting.A", self.A)
        require_positive("DribbleSetting.T", self.T)
        require_range("DribbleSetting.COR", self.COR, 0.0, 1.0, lo_open=True, hi_open=True)

    def ball(self, base: BallParams) -> BallParams:
        """``base`` with this setting's K_H and COR."""
        return base.with_(K_H=self.K_H, COR=self.COR)

    def hand(self, base: HandParams, t0: float = 0.0) -> HandParams:
        """The periodic hand of this setting whose cycle starts at ``t0`` (no ramp-in)."""
        return base.with_(A=self.A, T=self.T, t0=float(t0), ramp_duration=0.0, z_start=None)


def dribble_stability(setting: DribbleSetting, ball_base: BallParams, hand_base: HandParams) -> float:
    """|lambda| (spectral radius of the exact period map) of ``setting``; NaN where the exact
    route finds no dribbling orbit."""
    from systems.dribbling.cycle import poincare_eigenvalues

    res = poincare_eigenvalues(setting.ball(ball_base), setting.hand(hand_base))
    return float(res.spectral_radius) if res.found else float("nan")


class Dribble1DofPlayground(Playground):
    """The 1-DoF dribbler (module docstring). ``scenario``: a ``Dribble1DofScenario`` (the start:
    its ball, hand with ramp-in, observer and initial states). ``cycles``: one dict per finished
    hand cycle: ``t`` (its start [s]), ``setting``, ``ball_apex`` / ``hand_apex`` [m] (highest
    ball centre / spring anchor), ``contact`` (a hand contact in the cycle), ``floor_impacts``."""

    name = "dribble-1dof"
    fps = 60.0
    SLIDERS = (("K_H", "K_H [N/m]", 50.0, 5000.0, 10.0), ("A", "A [m]", 0.05, 0.30, 0.005),
               ("T", "T [s]", 0.30, 1.00, 0.01), ("COR", "floor COR", 0.30, 0.95, 0.01))
    LAMBDA = "|lambda|"
    NEW_BALL = "New ball"

    def __init__(self, meshcat: Meshcat, *, scenario: Dribble1DofScenario | None = None, realtime_rate: float = 1.0):
        from diagrams.dribbling.one_dof import Dribble1DofScenario
        from diagrams.dribbling.replay import dribbling_1dof_scene

        super().__init__(meshcat, realtime_rate=realtime_rate)
        self.scenario = Dribble1DofScenario() if scenario is None else scenario
        if not isinstance(self.scenario, Dribble1DofScenario):
            raise ValueError(f"scenario must be a Dribble1DofScenario, got {type(self.scenario).__name__}")
        if self.scenario.ball_model != "exact":
            raise ValueError(f"scenario.ball_model = {self.scenario.ball_model!r}: the playground runs the 'exact' ball")
        s = self.scenario
        start = DribbleSetting(K_H=s.ball.K_H, A=s.hand.A, T=s.hand.T, COR=s.ball.COR)
        for key, label, lo, hi, step in self.SLIDERS:
            meshcat.AddSlider(label, lo, hi, step, getattr(start, key))
        meshcat.AddSlider(self.LAMBDA, -1.0, 3.0, 0.001, -1.0)
        meshcat.AddButton(self.NEW_BALL)
        dribbling_1dof_scene(meshcat, s.ball.r_B)
        meshcat.SetObject("lamp", Sphere(0.04), Rgba(1.0, 1.0, 1.0, 1.0))
        meshcat.SetTransform("lamp", RigidTransform([0.0, -0.4, 1.2]))
        meshcat.SetCameraPose([1.6, -1.6, 1.1], [0.0, 0.0, 0.5])
        self._executor = concurrent.futures.ThreadPoolExecutor(max_workers=1)
        self._stability: dict[DribbleSetting, concurrent.futures.Future[float]] = {}   # |lambda| per setting
        self._shown: tuple[DribbleSetting, bool] | None = None   # the setting whose |lambda| is displayed
        self._new_ball_clicks = 0
        self.cycles: list[dict[str, Any]] = []
        self.setting = start
        self.requested = start
        self._build(s.ball, s.hand, t=0.0)
        sim_ctx = self.simulator.get_mutable_context()
        self.parts["ball"].set_ball_state(self.parts["ball"].GetMyMutableContextFromRoot(sim_ctx),
                                          *s.ball_initial_state)
        obs = self.parts["observer"]
        obs.set_initial_estimate(obs.GetMyMutableContextFromRoot(sim_ctx), *s.observer_initial_state)
        self.simulator.Initialize()
        hand = s.hand
        k = math.floor((max(hand.ramp_duration, 0.0) - hand.t0) / hand.T) + 1
        self._boundary_ms = round(1000.0 * (hand.t0 + k * hand.T))
        self._cycle_start = 0.0
        self._frames = 0
        self._request_stability(start)
        self._draw()

    # -- the diagram of a setting and the hand-over between cycles --
    def _build(self, ball: BallParams, hand: HandParams, *, t: float) -> None:
        from diagrams.dribbling.one_dof import build_dribbling_1dof_diagram

        s = self.scenario
        diagram, parts = build_dribbling_1dof_diagram(ball, hand, gains=s.observer.gains(ball),
                                                      contact_threshold=s.observer.contact_threshold)
        sim = make_simulator(diagram, s.simulator_config)
        sim.get_mutable_context().SetTime(float(t))
        sim.set_target_realtime_rate(self.realtime_rate)
        self.diagram, self.parts, self.simulator = diagram, parts, sim
        self.ball_params, self.hand_params = ball, hand

    def reinitialise(self, setting: DribbleSetting) -> None:
        """Continue from the present state with ``setting`` (the hand's new cycle starts now):
        build its diagram and copy the ball's and the observer's discrete state into it at
        the same time (the ball's force and phase follow from its state under the new flow)."""
        old_ctx = self.simulator.get_context()
        old_ball, old_obs = self.parts["ball"], self.parts["observer"]
        t = old_ctx.get_time()
        bc_old = old_ball.GetMyContextFromRoot(old_ctx)
        oc_old = old_obs.GetMyContextFromRoot(old_ctx)
        groups_ball = [bc_old.get_discrete_state(i).CopyToVector() for i in range(bc_old.num_discrete_state_groups())]
        groups_obs = [oc_old.get_discrete_state(i).CopyToVector() for i in range(oc_old.num_discrete_state_groups())]
        s = self.scenario
        self._build(setting.ball(s.ball), setting.hand(s.hand, t0=t), t=t)
        ctx = self.simulator.get_mutable_context()
        ball, obs = self.parts["ball"], self.parts["observer"]
        bc, oc = ball.GetMyMutableContextFromRoot(ctx), obs.GetMyMutableContextFromRoot(ctx)
        for i, v in enumerate(groups_obs):
            oc.SetDiscreteState(i, v)
        events = groups_ball[ball.GROUP_EVENTS]
        if events[ball.DISCRETE_RESTING] > 0.5:     # a resting ball stays as it is
            for i, v in enumerate(groups_ball):
                bc.SetDiscreteState(i, v)
        else:                                        # force and phase under the new flow at t_state
            t_state = float(events[ball.DISCRETE_T_STATE])
            ctx.SetTime(t_state)
            ball.set_ball_state(bc, *groups_ball[ball.GROUP_STATE])
            ctx.SetTime(t)
            bc.SetDiscreteState(ball.GROUP_EVENTS, events)
        self.simulator.Initialize()
        self.setting = setting

    def _new_ball(self) -> None:
        """A new ball thrown up into the hand from the scenario's start state, at the present time."""
        ctx = self.simulator.get_mutable_context()
        ball, obs = self.parts["ball"], self.parts["observer"]
        z, v = self.scenario.ball_initial_state
        ball.set_ball_state(ball.GetMyMutableContextFromRoot(ctx), z, v)
        obs.set_initial_estimate(obs.GetMyMutableContextFromRoot(ctx), z, v)
        self.simulator.Initialize()

    # -- controls --
    def read_setting(self) -> DribbleSetting:
        """The setting of the sliders now."""
        return DribbleSetting(**{key: float(self.meshcat.GetSliderValue(label))
                                 for key, label, *_ in self.SLIDERS})

    def _request_stability(self, setting: DribbleSetting) -> None:
        if setting not in self._stability:
            self._stability[setting] = self._executor.submit(dribble_stability, setting, self.scenario.ball,
                                                             self.scenario.hand)

    def stability(self, setting: DribbleSetting | None = None, *, wait: bool = False) -> float | None:
        """|lambda| of ``setting`` (default the requested one); None while it is being computed
        (``wait``: block until it is), NaN where there is no dribbling orbit."""
        setting = self.requested if setting is None else setting
        self._request_stability(setting)
        fut = self._stability[setting]
        if wait:
            return fut.result()
        return fut.result() if fut.done() else None

    def _show_stability(self) -> None:
        lam = self.stability()
        if lam is None:
            color = (0.6, 0.6, 0.6, 1.0)
        else:
            color = (0.1, 0.8, 0.2, 1.0) if lam < 1.0 else (0.9, 0.1, 0.1, 1.0)
        key = (self.requested, lam is None)
        if key != self._shown:
            self._shown = key
            self.meshcat.SetSliderValue(self.LAMBDA, -1.0 if lam is None or not np.isfinite(lam) else min(lam, 3.0))
        self.meshcat.SetProperty("lamp", "color", list(color), self._record_time(self.time))

    def _poll(self) -> None:
        setting = self.read_setting()
        if setting != self.requested:
            self.requested = setting
            self._request_stability(setting)
        clicks = self.meshcat.GetButtonClicks(self.NEW_BALL)
        if clicks > self._new_ball_clicks:
            self._new_ball_clicks = clicks
            self._new_ball()
        self._show_stability()

    # -- running --
    @property
    def time(self) -> float:
        return self.simulator.get_context().get_time()

    def _state(self) -> tuple[float, float, float]:
        ctx = self.simulator.get_context()
        p = self.parts
        z_ball = p["ball"].ball_state(p["ball"].GetMyContextFromRoot(ctx))[0]
        z_hand = p["hand"].get_output_port().Eval(p["hand"].GetMyContextFromRoot(ctx))[0]
        z_hat = p["observer"].GetOutputPort("ball_state_estimate").Eval(p["observer"].GetMyContextFromRoot(ctx))[0]
        return float(z_ball), float(z_hand), float(z_hat)

    def _draw(self) -> None:
        z_ball, z_hand, z_hat = self._state()
        tr = self._record_time(self.time)
        self.meshcat.SetTransform("ball", RigidTransform([0.0, 0.0, z_ball]), tr)
        self.meshcat.SetTransform("observer", RigidTransform([0.0, 0.0, z_hat]), tr)
        self.meshcat.SetTransform("hand", RigidTransform([0.0, 0.0, z_hand + 0.005]), tr)

    def _end_cycle(self) -> None:
        ctx = self.simulator.get_context()
        logs = {k: self.parts["log_" + k] for k in ("ball_state", "hand_state", "phase")}
        data = {k: lg.FindLog(ctx).data() for k, lg in logs.items()}
        _, n_impacts, _ = self.parts["ball"].floor_events(self.parts["ball"].GetMyContextFromRoot(ctx))
        z_ball, z_hand = data["ball_state"][0], data["hand_state"][0]
        self.cycles.append(dict(t=self._cycle_start, setting=self.setting,
                                ball_apex=float(z_ball.max()) if z_ball.size else float("nan"),
                                hand_apex=float(z_hand.max()) if z_hand.size else float("nan"),
                                contact=bool(np.any(data["phase"][0] == 1)), floor_impacts=n_impacts))
        for lg in logs.values():
            lg.FindMutableLog(ctx).Clear()
        self._cycle_start = self.time
        if self.requested != self.setting:
            self.reinitialise(self.requested)
        self._boundary_ms += round(1000.0 * self.setting.T)

    def _advance(self, until: float) -> None:
        t_frame = (self._frames + 1) / self.fps
        t_cycle = self._boundary_ms / 1000.0
        target = min(t_frame, t_cycle, until)
        self.simulator.AdvanceTo(target)
        if target >= t_cycle - 1e-12:
            self._end_cycle()
        if target >= t_frame - 1e-12:
            self._frames += 1
            self._poll()
            self._draw()

    def summary(self) -> dict[str, Any]:
        done = self.cycles
        return dict(cycles=len(done), setting=dataclasses.asdict(self.setting),
                    spectral_radius=self.stability(self.setting),
                    last_ball_apex=done[-1]["ball_apex"] if done else float("nan"),
                    ball_resting=self.parts["ball"].floor_events(
                        self.parts["ball"].GetMyContextFromRoot(self.simulator.get_context()))[0])

    def close(self) -> None:
        self._executor.shutdown(wait=False, cancel_futures=True)


# ---- dribble-elastic-arm ---------------------------------------------------------------------

class ElasticArmPlayground(Playground):
    """The elastic arm dribbling (module docstring). ``scenario``: a
    ``DribbleElasticArmScenario`` (hand, start sigma, seed, params); ``horizon`` [s]: the length
    of the link plan (the run ends there). ``history``: per drawn frame (t, sigma commanded,
    sigma in effect [deg], phi_des [rad], d_des [m], ball height [m])."""

    name = "dribble-elastic-arm"
    fps = 30.0
    SIGMA = "sigma [deg]"
    PHI = "set-point phi [deg]"
    D = "set-point d [m]"
    SIGMA_SHOWN = "sigma in effect [deg]"
    K_EFF = "K_eff [N/m]"

    def __init__(self, meshcat: Meshcat, *, scenario: DribbleElasticArmScenario | None = None,
                 horizon: float = ARM_HORIZON,
                 realtime_rate: float = 1.0):
        from diagrams.dribbling import elastic_arm as E
        from diagrams.dribbling.arm import lost_ball_monitor
        from diagrams.dribbling.replay import dribbling_arm_scene
        from systems.common.models import add_model
        from systems.elastic.springs import SIGMA_RANGE_DEG

        super().__init__(meshcat, realtime_rate=realtime_rate)
        self.scenario = E.DribbleElasticArmScenario() if scenario is None else scenario
        if not isinstance(self.scenario, E.DribbleElasticArmScenario):
            raise ValueError(f"scenario must be a DribbleElasticArmScenario, got {type(self.scenario).__name__}")
        self.horizon = require_positive("horizon", horizon)
        s, p = self.scenario, self.scenario.params
        hp = p.hand_trajectory
        self.built = E.build_elastic_arm_dribbling(duration=self.horizon, sigma_deg=s.sigma_deg, hand=s.hand,
                                                   seed=s.seed, params=p, inputs=True)
        b = self.built
        self.simulator = b.simulator
        self._arm_params = b.arm_params
        self._stiffness_model = b.stiffness
        diagram = b.diagram
        self.simulator.set_target_realtime_rate(self.realtime_rate)
        monitor, self._lost = lost_ball_monitor(b.ball, hp.T, t_first_contact_max=hp.ramp_duration + 3 * hp.T)
        self.simulator.set_monitor(monitor)
        phi0 = float(np.degrees(np.arctan2(-p.dribble_point[0], p.dribble_point[1])))
        d0 = float(np.hypot(p.dribble_point[0], p.dribble_point[1]))
        meshcat.AddSlider(self.SIGMA, SIGMA_RANGE_DEG[0], SIGMA_RANGE_DEG[1], 0.1, s.sigma_deg)
        meshcat.AddSlider(self.PHI, phi0 - 20.0, phi0 + 20.0, 0.5, phi0)
        meshcat.AddSlider(self.D, d0 - 0.1, d0 + 0.1, 0.005, d0)
        meshcat.AddSlider(self.SIGMA_SHOWN, SIGMA_RANGE_DEG[0], SIGMA_RANGE_DEG[1], 0.01, s.sigma_deg)
        meshcat.AddSlider(self.K_EFF, 0.0, 5000.0, 1.0, b.K_eff0)
        self._sigma_port = diagram.GetInputPort("stiffness_setting")
        self._setpoint_port = diagram.GetInputPort("setpoint")
        self._inputs: tuple[float, float, float] | None = None
        self._apply(self.read_controls())
        # the drawing: a plant of the arm's model (as the replays draw it), the ball, the estimate
        db = DiagramBuilder()
        plant, sg = AddMultibodyPlantSceneGraph(db, 0.0)
        add_model(plant, E.MODEL)
        plant.Finalize()
        self._vis = MeshcatVisualizer.AddToBuilder(db, sg, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
        self._draw_diagram = db.Build()
        self._draw_ctx = self._draw_diagram.CreateDefaultContext()
        self._draw_plant = plant
        dribbling_arm_scene(meshcat, p.ball.r_B, finger=p.finger, draw_fingers=s.hand == "fingers")
        target = np.array([p.dribble_point[0], p.dribble_point[1], 0.5])
        d = np.array([1.0, 0.3, 0.45])
        meshcat.SetCameraPose(target + 2.0 * d / np.linalg.norm(d), target)
        self.history: list[tuple[float, ...]] = []
        self._frames = 0
        self.simulator.Initialize()
        self._draw()

    def read_controls(self) -> tuple[float, float, float]:
        """(sigma [deg], phi_des [rad], d_des [m]) of the sliders now."""
        m = self.meshcat
        return (float(m.GetSliderValue(self.SIGMA)), float(np.radians(m.GetSliderValue(self.PHI))),
                float(m.GetSliderValue(self.D)))

    def _apply(self, inputs: tuple[float, float, float]) -> None:
        if inputs == self._inputs:
            return
        root = self.simulator.get_mutable_context()
        self._sigma_port.FixValue(root, np.array([inputs[0]]))
        self._setpoint_port.FixValue(root, np.array(inputs[1:]))
        self._inputs = inputs

    @property
    def time(self) -> float:
        return self.simulator.get_context().get_time()

    def _value(self, name: str) -> np.ndarray:
        sink = self.built.logs[name]
        return sink.get_input_port().Eval(sink.GetMyContextFromRoot(self.simulator.get_context()))

    def sigma_in_effect(self) -> float:
        """The stiffness setting the springs and ESP+ have now [deg]."""
        return float(self._value("sigma")[0])

    def K_eff(self) -> float:
        """The arm's vertical stiffness at the hand's contact point now [N/m] (at sigma in effect)."""
        n = self._arm_params.n
        return float(self._stiffness_model.at(self._value("x")[:n], self.sigma_in_effect()).K_eff)

    def _draw(self) -> None:
        n = self._arm_params.n
        q = self._value("x")[:n]
        ball = self._value("ball")[:3]
        est = self._value("est")
        pose = self._value("pose")
        t = self.time
        tr = self._record_time(t)
        self._draw_ctx.SetTime(t)
        self._draw_plant.SetPositions(self._draw_plant.GetMyMutableContextFromRoot(self._draw_ctx), q)
        self._vis.ForcedPublish(self._vis.GetMyContextFromRoot(self._draw_ctx))
        self.meshcat.SetTransform("ball", RigidTransform(ball), tr)
        self.meshcat.SetTransform("observer", RigidTransform(est), tr)
        R = RotationMatrix(pose[3:12].reshape(3, 3, order="F"))
        self.meshcat.SetTransform("fingers", RigidTransform(R, pose[:3]), tr)
        sigma = self.sigma_in_effect()
        assert self._inputs is not None   # set by _apply in __init__
        sigma_cmd, phi_des, d_des = self._inputs
        self.history.append((t, sigma_cmd, sigma, phi_des, d_des, float(ball[2])))
        if self._frames % 6 == 0:
            self.meshcat.SetSliderValue(self.SIGMA_SHOWN, sigma)
            self.meshcat.SetSliderValue(self.K_EFF, self.K_eff())
        for sink in self.built.logs.values():    # the playground keeps no logs: memory stays bounded
            sink.FindMutableLog(self.simulator.get_mutable_context()).Clear()

    def _advance(self, until: float) -> None:
        from systems.elastic.esp import EtaSolverError

        self._apply(self.read_controls())
        target = min((self._frames + 1) / self.fps, until, self.horizon)
        try:
            status = self.simulator.AdvanceTo(target)
        except EtaSolverError as err:
            self.failure, self.reason = "controller", f"ESP+ failed at t = {self.time:.3f} s: {err}"
            return
        if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition or self._lost["lost"]:
            self.failure = "ball_lost"
            self.reason = f"no hand contact for more than two cycles (detected at t = {self.time:.3f} s)"
        self._frames += 1
        self._draw()
        if self.time >= self.horizon - 1e-9 and self.failure is None:
            self.failure, self.reason = "plan horizon", f"the link plan ends at {self.horizon:g} s"

    def summary(self) -> dict[str, Any]:
        h = np.array(self.history) if self.history else np.zeros((0, 6))
        return dict(sigma_commanded=float(h[-1, 1]) if h.size else float("nan"),
                    sigma_in_effect=float(h[-1, 2]) if h.size else float("nan"),
                    K_eff=self.K_eff(), K_eff_start=self.built.K_eff0, frames=len(self.history))


# ---- catch -------------------------------------------------------------------------------------

class CatchPlayground(Playground):
    """Online catching, throw after throw (module docstring). ``throws``: one dict per finished
    throw: ``start`` (its start on the clock [s]), ``speed`` [m/s], ``angle_deg``,
    ``camera_sigma`` [m], ``release`` (the true release [u_r, w_r, nu_r, alpha_r, t_r]),
    ``success``, ``failure``, ``reason``. ``first_throw``: throw once at the start without a click."""

    name = "catch"
    fps = 30.0
    SPEED = "throw speed [m/s]"
    ANGLE = "throw angle [deg]"
    NOISE = "camera noise [mm]"
    THROW = "Throw"
    THROWS = "throws"
    CAUGHT = "caught"

    def __init__(self, meshcat: Meshcat, *, realtime_rate: float = 1.0, first_throw: bool = True):
        from diagrams.catching.online import PERTURB_DELAY, nominal_plan
        from diagrams.catching.throw_and_catch import LOW_EDGE, BallContact, add_catch_plant, set_start_state
        from systems.catching.camera import CameraParams
        from systems.catching.phases import REST_POSITION
        from systems.catching.robot import TABLE_I

        super().__init__(meshcat, realtime_rate=realtime_rate)
        self.contact = BallContact()
        self.plan = nominal_plan(self.contact)
        t_perturb = float(TABLE_I["t_r"]) + PERTURB_DELAY
        vu, vw = (float(v) for v in self.plan.path.velocity(t_perturb))
        self.nominal_speed = float(np.hypot(vu, vw))
        self.nominal_angle = float(np.degrees(np.arctan2(vw, vu)))
        meshcat.AddSlider(self.SPEED, round(0.9 * self.nominal_speed, 2), round(1.1 * self.nominal_speed, 2), 0.01,
                          self.nominal_speed)
        meshcat.AddSlider(self.ANGLE, round(self.nominal_angle - 5.0, 1), round(self.nominal_angle + 5.0, 1), 0.1,
                          self.nominal_angle)
        meshcat.AddSlider(self.NOISE, 0.0, 10.0, 0.5, 1e3 * CameraParams().sigma)
        meshcat.AddButton(self.THROW, "Space")
        meshcat.AddSlider(self.THROWS, 0.0, 1000.0, 1.0, 0.0)
        meshcat.AddSlider(self.CAUGHT, 0.0, 1000.0, 1.0, 0.0)
        db = DiagramBuilder()
        plant, sg, handles = add_catch_plant(db, self.plan.u_T, self.contact, LOW_EDGE)
        self._vis = MeshcatVisualizer.AddToBuilder(db, sg, meshcat, MeshcatVisualizerParams(role=Role.kProximity))
        self._draw_diagram = db.Build()
        self._draw_ctx = self._draw_diagram.CreateDefaultContext()
        set_start_state(handles, self._draw_ctx, REST_POSITION, self.contact)
        self._draw_plant = plant
        u_mid = 0.5 * self.plan.u_T
        meshcat.SetCameraPose([u_mid, -2.2, 0.6], [u_mid, 0.0, 0.3])
        self.throws: list[dict[str, Any]] = []
        self.trial: OnlineTrial | None = None
        self._clock = 0.0
        self._start = 0.0
        self._clicks = 0
        self._pending = 1 if first_throw else 0
        self._draw_plant_state(None)

    @property
    def time(self) -> float:
        return self._clock

    def read_throw(self) -> tuple[float, float, float]:
        """(speed [m/s], angle [deg], camera noise [m]) of the sliders now."""
        m = self.meshcat
        return float(m.GetSliderValue(self.SPEED)), float(m.GetSliderValue(self.ANGLE)), \
            1e-3 * float(m.GetSliderValue(self.NOISE))

    def _draw_plant_state(self, trial: OnlineTrial | None) -> None:
        if trial is not None:
            src = trial.handles.plant
            q = src.GetPositions(src.GetMyContextFromRoot(trial.simulator.get_context()))
            self._draw_plant.SetPositions(self._draw_plant.GetMyMutableContextFromRoot(self._draw_ctx), q)
        self._draw_ctx.SetTime(self._clock)
        self._vis.ForcedPublish(self._vis.GetMyContextFromRoot(self._draw_ctx))

    def _start_throw(self) -> None:
        from diagrams.catching.online import build_online_trial
        from systems.catching.camera import CameraParams

        speed, angle, sigma = self.read_throw()
        trial = build_online_trial(camera=CameraParams(sigma=sigma), replan=True, seed=len(self.throws))
        trial.simulator.set_target_realtime_rate(self.realtime_rate)
        self.trial, self._start, self._latched = trial, self._clock, (speed, angle, sigma)

    def _finish_throw(self, trial: OnlineTrial) -> None:
        from diagrams.catching.online import finish_online_trial

        r = finish_online_trial(trial)
        speed, angle, sigma = self._latched
        self.throws.append(dict(start=self._start, speed=speed, angle_deg=angle, camera_sigma=sigma,
                                release=r.true_release.tolist(), success=r.success, failure=r.failure,
                                reason=r.reason))
        _log.info("throw %d (%.2f m/s at %.1f deg, camera %.1f mm): %s", len(self.throws), speed, angle, 1e3 * sigma,
                  "caught" if r.success else f"{r.failure}: {r.reason}")
        self.meshcat.SetSliderValue(self.THROWS, float(len(self.throws)))
        self.meshcat.SetSliderValue(self.CAUGHT, float(sum(x["success"] for x in self.throws)))
        self.trial = None

    def _advance(self, until: float) -> None:
        from diagrams.catching.online import set_throw

        dt = 1.0 / self.fps
        clicks = self.meshcat.GetButtonClicks(self.THROW)
        self._pending += clicks - self._clicks
        self._clicks = clicks
        if self.trial is None and self._pending > 0:
            self._pending -= 1
            self._start_throw()
        if self.trial is None:            # waiting for a throw: the scene rests
            step = min(dt, until - self._clock)
            _sleep_frame(self.realtime_rate, step)
            self._clock += step
            return
        trial = self.trial
        s = trial.simulator.get_context().get_time()
        target = min(s + dt, trial.duration, until - self._start)
        if trial.true_release is None:
            target = min(target, trial.throw_time)
        trial.simulator.AdvanceTo(target)
        if trial.true_release is None and target >= trial.throw_time - 1e-12:
            set_throw(trial, *self._latched[:2])
        self._clock = self._start + target
        self._draw_plant_state(trial)
        if target >= trial.duration - 1e-12:
            self._finish_throw(trial)

    def summary(self) -> dict[str, Any]:
        return dict(throws=len(self.throws), caught=sum(x["success"] for x in self.throws),
                    outcomes=[("caught" if x["success"] else x["failure"]) for x in self.throws])


# ---- running ---------------------------------------------------------------------------------

def make_playground(name: str, meshcat: Meshcat, *, realtime_rate: float = 1.0, duration: float | None = None,
                    **options: Any) -> Playground:
    """The playground ``name`` (one of ``PLAYGROUNDS``) in ``meshcat``. ``options`` go to its
    class (``scenario=...`` for the dribblers, ``first_throw=`` for ``catch``); for the elastic
    arm ``duration`` sets the plan's length (default ``ARM_HORIZON``)."""
    if name == "dribble-1dof":
        return Dribble1DofPlayground(meshcat, realtime_rate=realtime_rate, **options)
    if name == "dribble-elastic-arm":
        return ElasticArmPlayground(meshcat, realtime_rate=realtime_rate,
                                    horizon=ARM_HORIZON if duration is None else duration, **options)
    if name == "catch":
        return CatchPlayground(meshcat, realtime_rate=realtime_rate, **options)
    raise ValueError(f"playground name = {name!r} is not one of {PLAYGROUNDS}")


def run_playground(pg: Playground, *, duration: float | None = None, record: str | Path | None = None) -> PlayResult:
    """Run ``pg`` until its stop button, its clock reaching ``duration`` [s] or a failure; with
    ``record`` (a path ending in .html) save the run as a self-contained HTML replay."""
    record = _check_record(record)
    if duration is not None:
        duration = require_positive("duration", duration)
    m = pg.meshcat
    if record is not None:
        m.StartRecording(frames_per_second=pg.fps, set_visualizations_while_recording=True)
        pg.recording = True
    t0, wall = pg.time, time.perf_counter()
    ended_by = None
    try:
        while ended_by is None:
            if pg.stop_requested():
                ended_by = "stop button"
            elif duration is not None and pg.time >= duration - 1e-9:
                ended_by = "duration"
            elif pg.failure is not None:
                ended_by = pg.failure
            else:
                pg.step(math.inf if duration is None else duration)
    finally:
        wall = time.perf_counter() - wall
        if record is not None:
            m.StopRecording()
            m.PublishRecording()
            record.parent.mkdir(parents=True, exist_ok=True)
            record.write_text(m.StaticHtml())
            pg.recording = False
    simulated = pg.time
    return PlayResult(name=pg.name, simulated=simulated, wall_time=wall,
                      realtime_factor=(simulated - t0) / wall if wall > 0 else float("inf"), ended_by=ended_by,
                      reason=pg.reason if ended_by == pg.failure else None, record=record, url=m.web_url(),
                      summary=pg.summary())


def _check_record(record: str | Path | None) -> Path | None:
    if record is None:
        return None
    path = Path(record)
    if path.suffix.lower() != ".html":
        raise ValueError(f"record = {str(record)!r} must be a file name ending in .html")
    return path


def play(name: str, *, duration: float | None = None, record: str | Path | None = None, realtime_rate: float = 1.0,
         meshcat: Meshcat | None = None, **options: Any) -> PlayResult:
    """Run the playground ``name`` (one of ``PLAYGROUNDS``, the module docstring) in ``meshcat``
    (default: a new Meshcat server; open its address, which Drake logs and the result's ``url``
    holds, in a browser) at ``realtime_rate`` (1: real time; 0: as fast as it goes), until "Stop",
    ``duration`` [s] of its clock or a failure; ``record``: save an HTML replay there. Bad
    arguments raise ``ValueError`` naming them before anything starts."""
    if name not in PLAYGROUNDS:
        raise ValueError(f"playground name = {name!r} is not one of {PLAYGROUNDS}")
    if duration is not None:
        duration = require_positive("duration", duration)
    require_range("realtime_rate", realtime_rate, 0.0, None)
    _check_record(record)
    meshcat = Meshcat() if meshcat is None else meshcat    # Drake logs its address
    pg = make_playground(name, meshcat, realtime_rate=realtime_rate, duration=duration, **options)
    try:
        return run_playground(pg, duration=duration, record=record)
    finally:
        pg.close()
