"""Acceleration observer and contact wrench estimation study, Figs. 22-23 of Haddadin et al.
(T-RO 2018), Sec. IV-D.

The elastic-joint LWR (``ElasticJointArm(lwr_arm_params())``) is held at q0 by the Cartesian
impedance controller (88) (desired pose = the {EE} pose at q0, started in static equilibrium).
An external wrench pulse EE_F_ext (FORCE FIRST, in {EE}, at the EE origin; default
(20 N, 10 N, 0, 0, 0, 0)) acts on the hand for t0 <= t < t1 (default 10 ms ... 30 ms). The
wrist sensor (500 Hz lag), the acceleration observer (66) (k_O) and the wrench estimator
(79)-(83) run alongside, with or without the external-torque compensation of Fig. 21.

``run_observer_study(...)`` returns an ``ObserverStudyResult`` with the arrays (logged every
``log_period``, default 0.1 ms):
    t (N,), qddot (N, 7) true link acceleration from the plant, qddot_hat (N, 7) observer
    output (held between its 1 ms updates), contact_wrench_true (N, 6),
    contact_wrench_estimate (N, 6) (both [f; m] in {EE}, about the EE origin).
``result.sampled()`` aligns qddot_hat[k] with qddot(t_k) on the 1 kHz grid (the error figures
use it: comparing a held sample with the current truth would mostly measure the hold).
``plot_observer_study(results, path)`` draws Fig. 22/23-style panels.

The study cannot fail in the sense of ``systems.common.failures``: there is no ball to lose and
no iterative controller (the impedance law (88) is explicit), so its result has no ``failure``.
"""
from __future__ import annotations

import logging
import os
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from systems.common.simulation import make_simulator
from systems.control.impedance import CartesianImpedanceController, ImpedanceParams, pose_vector
from systems.disturbances import WrenchPulse
from systems.elastic.arm import ArmParams, ElasticJointArm, lwr_arm_params
from systems.sensing import AccelerationObserver, ContactWrenchEstimator, ForceSensorParams, add_wrist_sensor

Q01 = np.zeros(7)
Q02 = np.array([0.0, 1.3, 0.0, 1.3, 0.0, 1.0, 0.0])
PULSE = (20.0, 10.0, 0.0, 0.0, 0.0, 0.0)
PULSE_WINDOW = (0.01, 0.03)

_log = logging.getLogger(__name__)


@dataclass
class ObserverStudyResult:
    """The logs of ``run_observer_study`` (module docstring) and its settings: the pose ``q0``,
    the observer gain ``k_O`` [1/s] (the mean of per-joint gains), ``compensate`` and ``meta``
    (integrator steps, the pulse and its window)."""

    t: np.ndarray
    qddot: np.ndarray
    qddot_hat: np.ndarray
    contact_wrench_true: np.ndarray
    contact_wrench_estimate: np.ndarray
    q0: np.ndarray
    k_O: float
    compensate: bool
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def acceleration_error(self) -> np.ndarray:
        """qddot_hat - qddot on the fine log grid (the held estimate against the current truth)."""
        return self.qddot_hat - self.qddot

    def sampled(self, period: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t_k, qddot(t_k), qddot_hat[k]) on the observer's sample grid: qddot_hat[k] is the
        estimate computed at t_k (read one log sample after t_k, where it is held), compared
        with the plant's acceleration at t_k. Removes the zero-order-hold lag from the errors."""
        dt = float(np.median(np.diff(self.t)))
        stride = int(round(period / dt))
        idx = np.arange(0, len(self.t) - 1, stride)
        return self.t[idx], self.qddot[idx], self.qddot_hat[idx + 1]

    @property
    def sampled_acceleration_error(self) -> np.ndarray:
        _, a, ah = self.sampled()
        return ah - a

    @property
    def wrench_error(self) -> np.ndarray:
        return self.contact_wrench_estimate - self.contact_wrench_true

    def summary(self, settle: float = 2e-3) -> dict[str, np.ndarray]:
        """Peak errors: accelerations on the sample grid (``sampled``), wrench on the log grid,
        and the wrench error excluding ``settle`` seconds after each pulse edge (sensor lag)."""
        ea = np.abs(self.sampled_acceleration_error)
        ew = np.abs(self.wrench_error)
        t0, t1 = self.meta.get("pulse_window", PULSE_WINDOW)
        keep = ~(((self.t >= t0) & (self.t < t0 + settle)) | ((self.t >= t1) & (self.t < t1 + settle)))
        return dict(peak_acc_error=ea.max(axis=0), peak_acc=np.abs(self.qddot).max(axis=0),
                    peak_force_error=ew[:, :3].max(axis=0), peak_moment_error=ew[:, 3:].max(axis=0),
                    settled_peak_force_error=ew[keep, :3].max(axis=0),
                    settled_peak_moment_error=ew[keep, 3:].max(axis=0))

    def save(self, path: str | os.PathLike[str]) -> None:
        """The arrays and the settings as an ``.npz``."""
        np.savez(path, t=self.t, qddot=self.qddot, qddot_hat=self.qddot_hat,
                 contact_wrench_true=self.contact_wrench_true, contact_wrench_estimate=self.contact_wrench_estimate,
                 q0=self.q0, k_O=self.k_O, compensate=self.compensate)


def build_observer_study(*, q0: ArrayLike, k_O: float | ArrayLike = 50.0, compensate: bool = False,
                         pulse: Sequence[float] | np.ndarray = PULSE, pulse_window: tuple[float, float] = PULSE_WINDOW,
                         arm_params: ArmParams | None = None, impedance: ImpedanceParams = ImpedanceParams(),
                         sensor: ForceSensorParams = ForceSensorParams(),
                         log_period: float = 1e-4) -> tuple[Diagram, dict[str, Any]]:
    """The Diagram of the study and its parts (dict); see the module docstring."""
    arm_params = arm_params or lwr_arm_params()
    b = DiagramBuilder()
    arm = ElasticJointArm(arm_params, builder=b)
    plant = arm.plant
    ctrl = b.AddNamedSystem("impedance", CartesianImpedanceController(arm_params, impedance))
    obs = b.AddNamedSystem("observer", AccelerationObserver(k_O, compensate_external_torque=compensate,
                                                            model=arm_params.model))
    est = b.AddNamedSystem("estimator", ContactWrenchEstimator(model=arm_params.model))
    sens = add_wrist_sensor(b, plant, params=sensor)
    pul = b.AddNamedSystem("pulse", WrenchPulse(plant, "hand", pulse, pulse_window))
    p_d, R_d = ctrl.ee_pose(np.asarray(q0, float))
    pose = b.AddSystem(ConstantVectorSource(pose_vector(p_d, R_d)))
    vel = b.AddSystem(ConstantVectorSource(np.zeros(6)))
    b.Connect(pose.get_output_port(), ctrl.GetInputPort("desired_pose"))
    b.Connect(vel.get_output_port(), ctrl.GetInputPort("desired_velocity"))
    b.Connect(arm.ports["motor_state"], ctrl.GetInputPort("motor_state"))
    b.Connect(ctrl.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    b.Connect(plant.get_body_poses_output_port(), pul.GetInputPort("body_poses"))
    b.Connect(pul.GetOutputPort("spatial_forces"), arm.ports["external_spatial_force"])
    b.Connect(arm.ports["link_state"], obs.GetInputPort("link_state"))
    b.Connect(arm.ports["joint_torque"], obs.GetInputPort("joint_torque"))
    b.Connect(sens.GetOutputPort("wrench_S"), est.GetInputPort("wrench_S"))
    b.Connect(arm.ports["link_state"], est.GetInputPort("link_state"))
    b.Connect(obs.GetOutputPort("joint_acceleration"), est.GetInputPort("joint_acceleration"))
    if compensate:
        b.Connect(est.GetOutputPort("tau_ext_estimate"), obs.GetInputPort("tau_ext_estimate"))
    logs = dict(
        qddot=LogVectorOutput(plant.get_generalized_acceleration_output_port(arm.arm_instance), b, log_period),
        qddot_hat=LogVectorOutput(obs.GetOutputPort("joint_acceleration"), b, log_period),
        wrench_true=LogVectorOutput(pul.GetOutputPort("wrench_B"), b, log_period),
        wrench_est=LogVectorOutput(est.GetOutputPort("contact_wrench_EE"), b, log_period),
    )
    diagram = b.Build()
    return diagram, dict(arm=arm, controller=ctrl, observer=obs, estimator=est, sensor=sens, pulse=pul, logs=logs)


def initialize_at_rest(diagram: Diagram, parts: dict[str, Any], context: Context, q0: ArrayLike) -> None:
    """Static equilibrium at q0: link at rest, theta holding q0, sensor at its static reading."""
    arm, sens = parts["arm"], parts["sensor"]
    q0 = np.asarray(q0, float)
    n = q0.size
    arm.set_state(context, q0, np.zeros(n), arm.static_equilibrium_motor_positions(q0), np.zeros(n))
    sc = sens.GetMyMutableContextFromRoot(context)
    sens.set_wrench(sc, sens.GetOutputPort("wrench_S_ideal").Eval(sc))


def run_observer_study(*, q0: ArrayLike, k_O: float | ArrayLike = 50.0, compensate: bool = False,
                       duration: float = 0.1, pulse: Sequence[float] | np.ndarray = PULSE,
                       pulse_window: tuple[float, float] = PULSE_WINDOW, log_period: float = 1e-4,
                       accuracy: float = 1e-6, **kw: Any) -> ObserverStudyResult:
    """Simulate the study (see module docstring) and return the logged arrays; ``kw`` go to
    ``build_observer_study`` (``arm_params``, ``impedance``, ``sensor``)."""
    diagram, parts = build_observer_study(q0=q0, k_O=k_O, compensate=compensate, pulse=pulse,
                                          pulse_window=pulse_window, log_period=log_period, **kw)
    sim = make_simulator(diagram, accuracy=accuracy, max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    initialize_at_rest(diagram, parts, ctx, q0)
    sim.Initialize()
    sim.AdvanceTo(duration)
    L = {k: v.FindLog(ctx) for k, v in parts["logs"].items()}
    t = L["qddot"].sample_times()
    return ObserverStudyResult(t=t, qddot=L["qddot"].data().T, qddot_hat=L["qddot_hat"].data().T,
                               contact_wrench_true=L["wrench_true"].data().T,
                               contact_wrench_estimate=L["wrench_est"].data().T,
                               q0=np.asarray(q0, float), k_O=float(np.mean(np.asarray(k_O, float))), compensate=bool(compensate),
                               meta=dict(steps=sim.get_num_steps_taken(), pulse=tuple(pulse),
                                         pulse_window=tuple(pulse_window)))


#: Acceleration errors below this [rad/s^2] are round-off (the q01 runs: about 2e-14): their
#: panel says so instead of drawing the noise as a signal.
ROUND_OFF = 1e-9


def _pose_name(q0: ArrayLike) -> str:
    for name, q in (("q01", Q01), ("q02", Q02)):
        if np.allclose(q0, q):
            return name
    return "q0"


def plot_observer_study(results: Iterable[ObserverStudyResult],
                        path: str | os.PathLike[str]) -> str | os.PathLike[str]:
    """Acceleration errors of axes 2-4 (Fig. 23 top) and force estimates (Fig. 23 bottom), one
    column per result (e.g. without / with compensation); saves a PNG at ``path``. A panel whose
    errors are round-off (below ``ROUND_OFF``) states their size instead of plotting them."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results = list(results)
    fig, ax = plt.subplots(2, len(results), figsize=(5 * len(results), 7.4), squeeze=False, sharex=True,
                           layout="constrained")
    for j, r in enumerate(results):
        ms = 1e3 * r.t
        tk, _, _ = r.sampled()
        ea = r.sampled_acceleration_error
        q0 = ", ".join(f"{x:g}" for x in np.round(r.q0, 2))
        ax[0, j].set_title(f"{_pose_name(r.q0)} = [{q0}] rad\nk_O = {r.k_O:g} 1/s, tau_ext compensation "
                           f"{'on' if r.compensate else 'off'}", fontsize=10)
        peak = float(np.max(np.abs(ea[:, 1:4])))
        if peak < ROUND_OFF:
            ax[0, j].axhline(0.0, color="0.4", lw=1)
            ax[0, j].set_ylim(-1, 1)
            ax[0, j].set_yticks([0.0])
            ax[0, j].text(0.5, 0.5, f"axes 2-4: zero to round-off\n(max |error| = {peak:.1e} rad/s^2)",
                          transform=ax[0, j].transAxes, ha="center", va="center", fontsize=10,
                          bbox=dict(facecolor="white", edgecolor="0.7"))
        else:
            for i in (1, 2, 3):
                ax[0, j].step(1e3 * tk, ea[:, i], where="post", label=f"axis {i + 1}")
            ax[0, j].legend(fontsize=8)
        ax[0, j].set_ylabel("qddot_hat - qddot [rad/s^2]")
        for i, c in zip(range(3), "rgb"):
            ax[1, j].plot(ms, r.contact_wrench_true[:, i], c + "--", lw=1)
            ax[1, j].plot(ms, r.contact_wrench_estimate[:, i], c, label=f"F_{'xyz'[i]} est.")
        ax[1, j].set_ylabel("EE force [N] (dashed: true)")
        ax[1, j].set_xlabel("t [ms]")
        ax[1, j].legend(fontsize=8)
    f, (t0, t1) = np.asarray(PULSE)[:3], PULSE_WINDOW
    fig.suptitle(f"Figs. 22-23: acceleration observer (66) and contact-wrench estimate (79)-(83); an external force "
                 f"[{', '.join(f'{x:g}' for x in f)}] N on the hand ({{EE}}) from {1e3 * t0:g} to {1e3 * t1:g} ms",
                 fontsize=12)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(out: str | os.PathLike[str] = "observer_study_out") -> None:
    """Both poses (q01, q02), three observer settings each: the ``.npz`` of every run and one
    figure per pose into ``out``."""
    from pathlib import Path
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, q0 in (("q01", Q01), ("q02", Q02)):
        res = []
        for k_O, comp in ((50.0, False), (50.0, True), (5.0, False)):
            _log.info("%s k_O=%g compensate=%s", name, k_O, comp)
            r = run_observer_study(q0=q0, k_O=k_O, compensate=comp)
            r.save(out / f"{name}_k{k_O:g}_{'comp' if comp else 'nocomp'}.npz")
            res.append(r)
        plot_observer_study(res, out / f"observer_study_{name}.png")


if __name__ == "__main__":
    main(*sys.argv[1:])
