"""Choosing the stiffness setting sigma of a variable-stiffness arm online: minimise a measured
per-cycle quantity (the peak motor power of a dribbling cycle) over an admissible interval of
sigma (where the 1-DoF exact map of the dribbling theory stays stable with margin; the caller
computes it, ``diagrams/dribbling/elastic_arm.py``).

Search: golden section on [lo, hi] (unimodal objective assumed; each evaluation is the mean of
``measure`` cycles after the VSA has reached the new setting and ``settle`` more cycles have
passed). It stops when the bracket is shorter than ``tol`` and settles on the better of its two
interior points. A minimum at an end of the interval is not bracketed: the search then closes
in on that end and its result is a bound (the optimum is at or beyond the end, within ``tol``),
which ``GoldenSectionSearch.bound`` and the system's ``adaptation_state`` say. The
search has no iteration cap: each evaluation shrinks the bracket by 0.618, so it ends
after at most ceil(log(tol / (hi - lo)) / log(0.618)) + 1 evaluations. ``GoldenSectionSearch`` holds the arithmetic (tested on the 1-DoF peak-power
curve, whose minimum is known); ``StiffnessAdaptation`` runs it as a 1 kHz Drake system whose
discrete state is the search's state, the VSA's setting and the cycle's running peak.

VSA rate: the setting moves towards its target at ``rate`` deg/s (default 20 deg/s, i.e. the
whole 0-10 deg range in 0.5 s; the paper gives no figure for the FSJ/BAVS adjusters, this is an
assumption of the order of the DLR variable-stiffness actuators' adjustment times).
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import LeafSystem

from systems.common.validation import require_int, require_positive

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0   # 0.618...
#: phases of the search
_C0, _D0, _C, _D, _DONE = 0, 1, 2, 3, 4


class GoldenSectionSearch:
    """Golden-section minimisation driven by measurements (``propose`` -> measure -> ``report``).

    The state is the vector ``state`` = [a, b, c, d, f_c, f_d, phase, evaluations]; a search can be
    restored from it (``from_state``), which is how ``StiffnessAdaptation`` keeps it in a Drake
    context.
    """

    SIZE = 8

    def __init__(self, lo: float, hi: float, tol: float):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"the interval [{lo!r}, {hi!r}] must be finite with lo < hi")
        require_positive("tol", tol)
        self.tol = float(tol)
        w = hi - lo
        self.state = np.array([lo, hi, hi - GOLDEN * w, lo + GOLDEN * w, np.nan, np.nan, _C0, 0], float)

    @classmethod
    def from_state(cls, state: ArrayLike, tol: float) -> GoldenSectionSearch:
        s = cls.__new__(cls)
        s.tol, s.state = float(tol), np.array(state, float)
        return s

    @property
    def done(self) -> bool:
        return int(self.state[6]) == _DONE

    def bound(self, lo: float, hi: float) -> str | None:
        """Whether the search (started on [lo, hi]) closes in on an end: "lo" when every
        comparison moved the bracket towards lo (its left end is still lo: the minimum is at
        or below lo + the bracket), "hi" likewise, None when the minimum was bracketed inside
        (the result is then interior, not a bound), and None while the search runs."""
        if not self.done:
            return None
        a, b = self.state[0], self.state[1]
        if a == lo:
            return "lo"
        if b == hi:
            return "hi"
        return None

    def propose(self) -> float:
        """The point to measure next (the best point once done)."""
        a, b, c, d, fc, fd, phase, _ = self.state
        phase = int(phase)
        if phase in (_C0, _C):
            return float(c)
        if phase in (_D0, _D):
            return float(d)
        return float(c if fc <= fd else d)

    def report(self, value: float) -> None:
        """The measured objective at the last proposed point."""
        s = self.state
        phase = int(s[6])
        if phase == _DONE:
            return
        s[7] += 1
        if phase in (_C0, _C):
            s[4] = value
        else:
            s[5] = value
        if phase == _C0:
            s[6] = _D0
            return
        a, b, c, d, fc, fd = s[:6]
        if b - a < self.tol:
            s[6] = _DONE
            return
        if fc <= fd:   # the minimum is in [a, d]
            b, d, fd = d, c, fc
            c = b - GOLDEN * (b - a)
            s[6] = _C
        else:          # in [c, b]
            a, c, fc = c, d, fd
            d = a + GOLDEN * (b - a)
            s[6] = _D
        s[:6] = a, b, c, d, fc, fd
        if b - a < self.tol:
            s[6] = _DONE


class StiffnessAdaptation(LeafSystem):
    """Per-cycle golden-section search of the stiffness setting minimising the peak motor power.

    .. pydrake_system::

        name: StiffnessAdaptation
        input_ports:
        - motor_torque
        - motor_state
        output_ports:
        - stiffness_setting
        - adaptation_state

    Inputs: ``motor_torque`` (n) the applied u, ``motor_state`` (2n) [theta, thetadot]; the power
    is P = sum_i u_i thetadot_i. Outputs: ``stiffness_setting`` (1) sigma [deg], the VSA's
    present setting (rate limited towards the target); ``adaptation_state`` (5) [target,
    last measured mean peak power [W], evaluations, done, bound] with bound -1 when the search
    closes in on ``lo``, +1 on ``hi`` (the result is then a bound, not an interior minimum: the
    optimum is at or beyond that end), 0 while the minimum is bracketed inside
    (``GoldenSectionSearch.bound``).

    Args:
        n: joints. sigma0: the setting at t = 0 [deg]. lo, hi: the admissible interval [deg].
        cycle: the dribbling period T [s]; cycles start at ``t_first + k T``.
        rate: VSA adjustment rate [deg/s] (20). settle, measure: cycles (2, 2) per evaluation.
        tol: bracket length [deg] at which the search stops (1).
        period: update period [s] (1 ms).
    """

    def __init__(self, n: int, sigma0: float, lo: float, hi: float, *, cycle: float, t_first: float = 0.0,
                 rate: float = 20.0, settle: int = 2, measure: int = 2, tol: float = 1.0, period: float = 1e-3):
        super().__init__()
        self.n = require_int("n", n, 1)
        self.search0 = GoldenSectionSearch(lo, hi, tol)
        self.tol = float(tol)
        self.cycle = require_positive("cycle", cycle)
        self.t_first = float(t_first)
        self.rate = require_positive("rate", rate)
        self.settle = require_int("settle", settle, 0)
        self.measure = require_int("measure", measure, 1)
        self.h = require_positive("period", period)
        # [sigma, cycle peak, cycle index, cycles at target, sum of peaks, last mean]
        self._vsa = self.DeclareDiscreteState(np.array([float(sigma0), -np.inf, -1.0, 0.0, 0.0, np.nan]))
        self._search = self.DeclareDiscreteState(self.search0.state.copy())
        self._u = self.DeclareVectorInputPort("motor_torque", n)
        self._m = self.DeclareVectorInputPort("motor_state", 2 * n)
        self.DeclarePeriodicDiscreteUpdateEvent(self.h, 0.0, self._update)
        deps = {self.xd_ticket()}
        self.DeclareVectorOutputPort("stiffness_setting", 1, lambda c, o: o.SetAtIndex(
            0, c.get_discrete_state(self._vsa).GetAtIndex(0)), prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("adaptation_state", 5, self._calc_state, prerequisites_of_calc=deps)

    def _calc_state(self, context, output):
        v = context.get_discrete_state(self._vsa).get_value()
        srch = GoldenSectionSearch.from_state(context.get_discrete_state(self._search).get_value(), self.tol)
        bound = srch.bound(self.search0.state[0], self.search0.state[1])
        output.SetFromVector([srch.propose(), v[5], srch.state[7], float(srch.done),
                              {"lo": -1.0, "hi": 1.0, None: 0.0}[bound]])

    def _update(self, context, discrete_state):
        t = context.get_time()
        v = discrete_state.get_mutable_vector(self._vsa).get_mutable_value()
        s = discrete_state.get_mutable_vector(self._search).get_mutable_value()
        srch = GoldenSectionSearch.from_state(s, self.tol)
        target = srch.propose()
        power = float(self._u.Eval(context) @ self._m.Eval(context)[self.n:])
        k = math.floor((t - self.t_first) / self.cycle + 1e-9) if t >= self.t_first else -1
        if k != int(v[2]):                      # a cycle ended: book its peak
            if int(v[2]) >= 0 and abs(v[0] - target) < 1e-9:
                v[3] += 1
                if v[3] > self.settle:
                    v[4] += v[1]
                if v[3] >= self.settle + self.measure:
                    v[5] = v[4] / self.measure
                    srch.report(v[5])
                    v[3], v[4] = 0.0, 0.0
            v[1], v[2] = -np.inf, float(k)
        if k >= 0:
            v[1] = max(v[1], power)
        target = srch.propose()
        step = self.rate * self.h                  # the VSA moves at its rate
        v[0] = v[0] + min(max(target - v[0], -step), step)
        if abs(v[0] - target) < 1e-12:
            v[0] = target
        s[:] = srch.state
