"""Catch planning for the 7-DoF LWR in 3-D: the phases P2-P4 of Schill and Buss (T-RO 2018) as a
MathematicalProgram on the rigid ``MultibodyPlant`` of ``urdf/lwr3_7dof.urdf`` with the catching
box (``systems.catching.catch_box.CatchBox3D``) welded to its hand, re-planned in flight.

Catch point. From a flight estimate (``Estimate3D``: the ball's state x_ref at t_ref and its
covariance) the predicted path is p_b(t) = p_ref + v_ref (t - t_ref) + g (t - t_ref)^2 / 2
(``ballistic3d.flight_state``). Candidate catch times t_c lie on a grid between the earliest
approach (``min_approach`` after the switch time) and the ball's fall below ``min_height``. A
cheap reachability test comes first (the box point within the arm's reach sphere around the
shoulder), then the inverse kinematics of the box pose at t_c: the ball's resting point P (the
box-fixed point ``ball_radius`` above the centre of the box bottom) on the path ``h0`` ahead of
the ball and the box normal n opposite the path direction e (the paper's equality form of (41)
for more than two actuated DoF: n = -e(alpha(u_E))), joint limits respected (damped least
squares, seeded from the current posture, the rest posture and ``catch_seeds``). A reachable
candidate passes when the closed-form P3 region ("What the LWR can catch") is not empty for the
box's speed capacity there (less two ``margin``) and the approach P2 (below: held, then the
quintic) to the P3 start state (q, qdot, qddot) of one of the region's first eight points fits
the joint speeds (the P3 start acceleration included: the box arrives decelerating along the path
at gamma - gamma_O, (17)); candidates are ranked by the smaller of the two margins. No reachable
candidate: failure ``"unreachable"``, before the ball arrives, nothing attempted. A warm re-plan keeps the catch time of the plan it
refines (and re-solves the rest), so that re-plans of a converging estimate converge.

P3, following (17)-(18), in 3-D. The flight of a ball is planar (the vertical plane of its
velocity), so the paper's path parameterisation (9)-(16) carries over: the box point P moves on
the ball's path with the 1-D speed nu_E, nu_E' = gamma_O(u_E) - gamma (17) with gamma_O = g . e
the path component of gravity (15) at the box, starting h0 ahead of the ball with
nu_E(0) = nu_O(t_c) + nu0 (18). The normal follows n = -e(path at P). The relative normal
acceleration of the ball in the box is then gamma(t) = n . (a_P - g) = gamma (constant, as in the
paper). The joint motion comes from the acceleration-resolved inverse kinematics of this 5-D
task (position of P, direction of n; the rotation about n and the arm's two redundant DoF are
resolved by the minimum-norm solution with a null-space pull to the catch posture, a documented
choice in place of the paper's virtual joint (36)), integrated with semi-implicit Euler steps of
``step`` seconds, with task feedback so that the integrated motion stays on the path.

P2 (approach, ``approach_motion``) goes from the start state (the current arm state for the first
plan, the active plan's state at the switch time for a re-plan) to the P3 start state (q, qdot,
qddot) at t_c. From rest (a first plan, or a re-plan of a plan still held in its P2) the arm is
first held for d, chosen on a grid of eight points in [0, T2 - min_approach] to minimise the
motion's largest joint speed or acceleration over its limit: the P3 start moves fast (the box at
nu_E(0) along the path) from a posture near the ready one, and a motion over the whole approach
winds back first and peaks higher (the measured earlier start times 0.1-0.35 s for every throw
were worse; here d is chosen per P3 motion). After the hold the motion is the quintic through the
two end states plus, per joint, two shaping bumps u^3 (1 - u)^3 and u^3 (1 - u)^3 (2 u - 1) (u the
normalised time; both vanish with their first two derivatives at both ends, so the end states
stay exact) whose amplitudes minimise that joint's largest speed or acceleration over its limit
(two grids of 9 x 9): a septic. Why: the P3 start state decelerates along the path (gamma -
gamma_O, (17)), so the approach's speed peaks before t_c, and a quintic peaks at 1.875 times the
mean speed of a joint that travels far; the bumps flatten that bell (a rest-to-rest move: 1.39
times the mean speed) where the joint's acceleration allows. Measured on the margin map below
(the 30 exact throws): 15 instead of 14 cold plans, 7 instead of 9 "unreachable" (the approach
of seeds 0 and 12 now fits); in flight 26 instead of 19 of 80 (below). Tried and not adopted: a
held time per joint (each joint's own least peak): 11 instead of 14 of the 30 exact-throw cold
plans of the margin map below, as the per-joint choices jump with z and the repair's finite
differences stall; a re-plan's approach as the correction of the active plan's approach (that
approach plus a septic from rest to the change of the P3 start state, ``joint_path``'s
corrected segment in 3-D): for the first in-flight re-plans its peak exceeded the fresh motion's
(the catch point of the kept catch time moves 9-16 cm for the throws of the spread, the P3 start
joint speeds 0.2-2 rad/s), no change on 40 trials.

P4 (braking, ``_Problem.p4``), physically: P3 ends with the box running back up the path at
|nu_E(t_f)| ~ 1.2-1.8 m/s and accelerating that way at gamma - gamma_O ~ 13-18 m/s^2 (17). The
braking starts decelerating this run-back at once, in the path coordinate of P3: the box point
keeps to the ball's path (the same acceleration-resolved inverse kinematics with task feedback,
``p4_steps`` steps, the feed-forward of each step's middle), the path acceleration a(t) = nu_E'
ramps linearly in ``p4_ramp`` from gamma_O - gamma to the braking a_b, holds it, and ramps to 0 at
T_b = T4 - ``p4_settle``, a_b = -(nu_E(t_f) + a_0 T_r / 2) / (T_b - T_r) such that nu_E(T_b) = 0
(``p4_profile``). With the normal along the path, n . (a_P - g) = gamma_O - a(t): (17) continued
with gamma(t) falling from gamma to gamma_O - a_b, which the pressing bound h^(1,4) of (43) holds
above ``gamma_min_p4`` (the search's T4 from a_b = ``p4_braking`` fractions of gamma_O -
gamma_min_p4 (1 + margin), ``p4_durations``); meanwhile the normal turns towards n + ``p4_upright``
z (a quintic smoothstep: gravity presses the ball harder as the box turns, and the box rests half
upright) and the null-space pull fades out over the ramp. The box's speed then exceeds its P3 end
speed by at most |a_0| T_r / 2 (the ramp's triangle), against 2.0-2.3 m/s for the joint-space
minimum-jerk quartic stop used before (which kept accelerating the run-back). A minimum-jerk
quintic of ``p4_settle`` takes the braked arm (the redundant motion's remainder) to rest. Why the
path coordinate and not a joint-space stop: the stop's shape is the braking's, the pressing bound
is linear in it, and its one number (T4) stays a decision variable of (42). Its limit: the box
runs back 0.1-0.3 m up the path, away from the shoulder; where the arm is near its reach there
(3 of the 30 throws of the margin map below) the braking diverges at the stretched elbow and is
infeasible ("P4 integration"). The paper plans P2 and P4 with (43); the quintics are the closed
forms the 2-D online route uses in flight (``systems.catching.joint_path``).

The program (42). Decision variables z = [gamma, t_f, nu0, T4]. Cost -kappa gamma_min t_f
(kappa of (21), gamma_min/max = gamma -+ delta_gamma), plus a small proximity term to the warm
start. Constraints, evaluated at every integration step of P3 and at ``phase_samples`` instants
of P2 and P4, each row scaled by its limit:

* (40) and the datasheet: |tau_i| <= tau_max_i (torques by the plant's inverse dynamics (35),
  ``CalcInverseDynamics`` with gravity, the box's mass included), |qdot_i| <= qdot_max_i,
  |qddot_i| <= qddot_max_i, q_min_i <= q_i <= q_max_i, all phases, each limit shrunk by
  ``margin`` (so that the dense check of the interpolated plan holds);
* (41) in 3-D: the tracking of the path and of the normal (|P - p_path| <= ``tracking_tolerance``,
  angle(n, -e) <= ``normal_tolerance_deg``) and the relative normal acceleration measured on the
  arm's motion, n . (a_P - g) in [gamma_min, gamma_max] (a_P = J qddot + Jdot qdot of the plant);
* the walls: the largest rebound after the first impact, (24) with x(0) = (h0, nu0) at the worst
  corner of the estimate's 2-sigma box, stays below the walls (wall_height - ball_radius), and
  the ball's lateral offset from the box axis stays within the box's play until it lands (the
  first P3 sample at which the free ball has reached the bottom);
* the Zeno bound: the maximal Zeno time (27)-(28) from the same corners is at most t_f, i.e. the
  ball is at rest in the box by the end of P3 (29) (which needs UZAS (20): gamma's lower bound
  keeps rho^2 < gamma_min / gamma_max);
* P4, h^(1,4) of (43): the ball stays pressed, n . (a_P - g) >= ``gamma_min_p4``, at every step of
  the braking and the settle's samples.

The joint position, speed and acceleration limits of P2 and of P4's settle are also sampled at
eight times as many instants (the quintics are cheap to sample): a re-plan's approach from a
moving state peaks between the phase samples.

Solving. (42) is solved in two steps, each bounded by a count (never the wall clock):

1. The structured search. The closed-form region of P3 (``p3_region``, below) gives, for the
   catch point and the box's speed capacity there, the points (gamma, t_f, nu0) that meet UZAS,
   the walls, the Zeno bound and the box speeds, best first; each is evaluated with the P4
   durations of its braking fractions ``p4_braking`` (``p4_durations``: one P2/P3 motion per point,
   P4 re-evaluated) through the plant, at most
   ``cold_evaluations`` per catch candidate and ``catch_tries`` candidates. The first point
   within every constraint is the plan (status "feasible point of the structured search").
2. The repair: if none is, SNOPT (``solver``; the other solver only when it is not available,
   never both: IPOPT spent 43 s of CPU in one 10-iteration repair of these 1300 rows, measured)
   from the least violating point, at most ``cold_iterations`` major iterations (and 20 times
   as many minor ones) and ``repair_gradients`` gradient evaluations (SNOPT's line searches
   evaluate gradients too: 17 in the 10 major iterations of one repair, measured; Drake stops
   SNOPT at the callback's exception), gradients by forward differences; a point within every
   constraint at the iteration limit, or the best evaluated one at the gradient budget, is
   accepted ("... (feasible: kept)"). SNOPT gets, per named constraint, the rows within 0.25
   (scaled) of their limit at the start point one by one and the largest of the others as one
   row (``_RepairRows``: the same feasible set; of the ~7300 rows about 1 % lie within 0.1 of
   their limit, and the work outside the function evaluations (SNOPT's, and Drake's handling of
   the autodiff rows) grows with the row count: 48 ms per gradient evaluation for 7300 rows and 4
   variables, 2.5 ms for 1000, measured).

The returned plan is the cubic spline with continuous second derivatives through the samples of
all three phases; ``check_plan`` re-evaluates it densely (position, speed, acceleration, torque
limits, the acceleration band and the pressing bound) through the plant, independent of the
program's variables, and a plan that violates any of them, or whose solve did not succeed, is
returned with ``success`` False, failure ``"planner"``, the solver status and the violated
constraints, never as a plan.

Warm re-plans (in flight) keep the catch time of the plan they refine (a cold choice of the catch
point when its inverse kinematics fails for the new estimate) and evaluate, within
``warm_evaluations``: its solution z, z with the box entering P3 5 and 10 % slower, then the
region's points; the joint, torque and P4 rows may use half of ``margin`` (the reserve the cold
plan leaves; the dense check holds the true limits); ``warm_iterations`` (default 0) SNOPT
iterations after that.

Speed (measured, ``benchmarks/arm_catch_planner.py --repeats 5 --cold-spread 30``, the nominal
throw of ``diagrams.catching.arm3d``, thread CPU time, the least of the repeats, on the project's
2-core machine at a load of 0.9-1.2, the previous code measured in the same minutes): the median
of eight warm re-plans 14.6 ms (39.8 ms before; target 50 ms met, moonshot 10 ms not; a kept
warm start is one evaluation, the IK, the spline and the dense check; a failed one returns
without the dense check), the nominal cold plan 38 ms (95 ms; its region's first point is
feasible: one evaluation), the cold plans that know the throw of the human-like spread (seeds
0-29) median 37 ms (57), the slowest 0.52 s (seed 0, stopped at the gradient budget of 14;
1.17 s before with 17 gradients: target <= 1 s for every cold plan met), seed 4 0.50 s (13
gradients; 0.66 s), seed 12 0.34 s (0.60 s). One evaluation of the motion and constraints 8 ms
(16 P3 steps, 14 P4 braking steps, the shaped approach, 12 samples in P2 and the settle with the
inverse dynamics at each), the dense check 6-6.6 ms for its ~1100 samples (the torques and
n . (a_P - g) in one vectorised pass, ``_ChainDynamics``, 4.2-4.4 ms; the plant's per-sample
calls before, which gave the same figures to 1e-13, took 28-32 ms; load 2). The load moves these
twofold: at 8.5-11.5 the warm median measured 24-28 ms (54 ms before) and the slowest cold plan
0.95 and 1.10 s in two runs (one plan's CPU varies by up to 40 % between back-to-back runs
there). Of the eight re-plans (3 mm, 15 mm/s perturbations) all eight succeed. Before the
search (SNOPT from an analytic guess, IPOPT as fallback): 2.9 s cold, 552 ms warm median, and
minutes for a reachable throw outside the region. The recorded benchmark
(``benchmarks/results/arm_catch_planner.json``, load 0.7-1, a later run of the same code): warm
median 20.7 ms, nominal cold plan 62 ms, the spread's cold plans median 38 ms and at most 0.60 s
(seed 0).

What the LWR can catch: the P3 region in closed form (``p3_region``). In the path coordinates of
(17) the ball lands at the relative speed v = -nu0 > 0 on a box running at nu_E(0) = nu_O - v
along the path; the box then changes its speed at the constant rate gamma_O - gamma, gamma_O =
g . e (15). With h0 ~ 0, gamma_min/max = gamma -+ delta_gamma and H = wall_height - ball_radius:

* (24) walls: rho^2 v^2 / (2 gamma_min) <= H;
* (29) Zeno: t_f >= Z_max = beta(delta) v / gamma_min ((27)-(28) at h = 0), beta(delta) =
  2 rho (1 + rho) / (1 - rho^2 delta), delta = gamma_max / gamma_min < 1 / rho^2 (20);
* the box speeds within the capacity C along the path (``ArmModel.speed_capacity``, the joint
  speed limits): nu_O - v <= C and nu_O - v - (gamma - gamma_O) t_f >= -C.

The best choice is v = nu_O - C (the box at its capacity at the impact), and then a P3 exists iff
beta(delta) (nu_O - C) (1 + (delta_gamma - gamma_O) / gamma_min) <= 2 C for some gamma_min within
the walls' and t_f's bounds. Since Table I's delta_gamma = 10 m/s^2 exceeds g, the last factor is
> 1 at every catch point; a steeply descending point (gamma_O close to g) and a narrow band help.
The least capacity C this needs (``least_capacity``; the defaults, 2-sigma corners of 0, walls
0.05 m):

    ball along the path nu_O, gamma_O      delta_gamma 10    5        3   [m/s^2]
    4.40 m/s, 7.12 m/s^2 (46.5 deg down)   1.94        1.59     1.49 m/s
    4.61 m/s, 7.33 m/s^2 (48.3 deg down)   2.03        1.66     1.50
    4.87 m/s, 7.59 m/s^2 (51 deg down)     2.14        1.75     1.63

Taller walls (0.10 m) change these by at most 0.08 m/s: t_f's bound (0.25 s, Table II) and the
box speeds bind, not the walls, so the box keeps Table I's size class (0.10 m bottom, 0.05 m
walls; ``catch_box``). The LWR's capacity along a throw that passes in front of its base heading
at it is at most 1.07 m/s (200 IK seeds per point): no P3 at any delta_gamma; beside the arm
(|y| ~ 0.6 m, x in [-0.1, 0.3] m, z in [1.1, 1.5] m) the path is tangential to the base and
shoulder rotations and the capacity reaches 2.0-2.2 m/s. The scene's nominal throw arrives there
(``diagrams.catching.arm3d``) and is planned with ``DELTA_GAMMA`` = 5 m/s^2 (its docstring: the
realised band of the simulated arm is wider). At that capacity the box ends P3 running back up
the path at about 1 m/s; P4 brakes it with the ball pressed at >= ``gamma_min_p4`` = 2 m/s^2.
Where the human-like spread fails (measured, ``benchmarks/arm_catch_planner.py --margin-map 30``,
``ThrowSpread3D()`` seeds 0-29, a cold plan that knows the throw exactly, from rest at
``READY_POSTURE`` 0.25 s after the release): 15 of 30 plans succeed, 8 fail ("planner"), 7 find
no candidate ("unreachable"); with the plain quintic P2 14, 7 and 9. With a joint-space quartic
P4 and an unheld P2 quintic instead: 7 succeed, 18 fail, 5 are "unreachable". What binds the 7
"unreachable" throws (2, 9, 10, 15, 16, 18, 27): for 6 no point of the path has a P3 region at
the planner's IK solutions (13-19 of the 24 candidate times have no IK solution, the others a
box capacity below the region's least capacity), while 5 random IK seeds per point find points
whose capacity exceeds it by 7-8 % (the arm's redundancy, but far from the ready posture, so no
approach); for 1 (16) the approach exceeds the elbow J4's speed limit by 11 % (15 % with the
plain quintic; the P3 start itself needs 0.95 of it). These throws are the spread's edges: the
azimuth 2.4-3 deg (the path 8-10 cm nearer the base or farther out) or the speed +-4-5 %. Their
redundancy measured: at 11 of the 24 candidate times (19 for seed 9) the wrist centre is beyond
the elbow's reach around the shoulder; where postures with enough box speed exist (120 random IK
seeds at the best catch time: 3.4-7.9 % spare) they lie 1.25-1.47 s of full-speed joint travel
from the ready posture, against an approach of 0.34-0.38 s. Tried and not adopted: a walk on the
catch pose's 2-D self-motion manifold from the IK posture up the box's speed capacity: 16 of 30
(seed 5 newly planned; 16 and 18 then fail as "planner"), online the same trials caught (21 of
80), the cold plans' median CPU 0.074 -> 0.105 s and a second one over 1 s; the nearest posture
by Drake's ``InverseKinematics`` with a speed-scaled posture cost: 14 of 30, 8 "unreachable". The P3
region is not what binds the others: at the chosen catch point the box's capacity (less two
margins) exceeds the region's least capacity by 5-21 %, the best point of the path is within
0-4 points of the chosen one, and 10 random IK seeds (the box's rotation about its normal
included) add 0-4 points there. At the region's first point (23 throws with a candidate) the P3
joint speeds reach 0.80-0.95 of their limits, the shaped P2 approach 0.81-0.95 (its peak is the
P3 start's: the held, unshaped quintic reached 0.82-0.97) and the P4 braking 0.72-0.89 in 17,
1.02-1.21 in 3 and diverged in 4 (the box running back out of the arm's reach, module docstring
"P4"). The failures that remain: the braking out of reach (4: seeds 1, 5, 7, 24; a harder
braking, ``p4_braking`` = (1.0, 0.8, 0.6), or four fractions with 12 search evaluations, leaves
the 30 plans at 15) and P3's joint accelerations with the walls and the Zeno bound at the
repair's end (4: 0, 14, 25, 28; 1-16 % beyond). The waiting posture, measured on the same 30 throws (the rest posture and a seed of
the catch IK): the box at the nominal catch point moved 0.1, 0.15 or 0.2 m back up the path (a
run-up; the box's capacity there 2.03, 1.91, 1.48 m/s against 2.15): 15, 13, 10 of 30 with the
plain quintic; the mean P3 start posture of the successful plans, or of all planned ones: 12, 14;
none adopted (the ready posture's speed reserve towards the catch matters less than the box's
capacity at it). The nominal flight time (the same arrival point, the ready posture re-solved by
IK for the arrival direction, from rest at 0.25 s): 0.55 s 1 of 30 (the ball arrives 42 deg
down, flatter, the P3 region empty at most points), 0.62 s 15, 0.70 s 9 (54 deg down, the box's
capacity 1.94 m/s). Measured before, without effect on the 20 first seeds (3 of 20 cold plans each): 30
instead of 8 search evaluations (with T4 up to 1 s), 40 SNOPT iterations, the P3 region on a 4
times finer nu0 grid, t_f up to 0.35 s, a region ranking by the 1-D P4 stop's peak speed and
braking; worse: the approach starting at 0.1, 0.175 or 0.3 s for every throw (0 of 20) or 0.35 s
(1 of 20), the ``margin`` 0.03 (1 of 20); other nominal arrival points (z 1.45 m, x -0.1-0.2 m, y
0.5-0.7 m) lower the capacity over the least capacity (1.29 at the nominal point; 0.92-1.26 there);
lower releases or longer flights (release height 1.3-1.6 m, 0.62-0.75 s) raise it to 1.30-1.38,
but from the ready posture of the fastest box there 0-2 of 20 cold plans succeed (the region's
ratio does not predict the plan: P2 and P4 bind); better: delta_gamma = 3 (8 of 20 cold plans,
4 of 20 online), not adopted (the simulated arm's band is wider still, ``DELTA_GAMMA``). The
headroom, by ablation before (the program's rows of a phase and the dense check dropped, seeds
0-19): without P4's rows 9 of 20 cold plans succeeded, without P2's 7, without both 12; the held
approach and the braking along the path give 8 of these 20 (3 before). So even a P2 and a P4 that
never bind would leave the exact-throw plans at about 60 % of this spread: the 90 % target needs a
faster box than the LWR gives along this path at this band (or a slower throw), not a better
search.

In flight (``run_arm_catch``, ``ThrowSpread3D()``, 3 mm cameras, the first 80 seeds of the success
table's cells, ``numpy.random.SeedSequence(0)``): 26 of 80 caught (19 with the plain quintic P2:
9 throws gained, 2 lost; an in-flight plan accepted in 19 trials against 8), 54 "planner"; with
the plain quintic 15 of the 61 failures were "dropped" before the classification of
``diagrams.catching.arm3d.classify_catch`` named them: in all fifteen no
in-flight plan was accepted (every re-plan refused), the arm ran the nominal plan, and
the ball met its box at the rim (4.3-6.1 cm off its axis in the five examined, against the 5 cm
inner half-width, at the walls' top) and fell, never within 7.5 cm of the resting point: not the tracking of the
flexible arm (no plan made for the throw was run), the planner's failure. The exact-throw plans
above do not carry over because the in-flight re-plans keep the catch time of the plan they
refine (the nominal one, made before the throw): at that time the catch point of the throws of
the spread lies 9-16 cm from the nominal one (6-12 cm at the path's closest point to it: the
azimuth moves the path sideways), the first re-plans (t = 0.2-0.25 s) miss the joint speeds and
accelerations by 3-15 % (the later ones, with the arm on the nominal approach, by 70-260 %), and
the arm follows the nominal plan past the ball. Measured on 20 of these trials (7 caught) and
not adopted: the first attempt 25 ms earlier (``max_position_sigma`` 0.03: at t = 0.175 s), and
eight warm evaluations with gamma raised by 3-9 m/s^2 and the box 5-15 % slower (the walls (24)
and the joint speeds of the kept point were 1-9 % and 6-7 % beyond at the first attempts of the
failing trial examined): 7 of 20 each, the same trials; the kept point stays the least
violating. Tried and not adopted, on the first attempt's
exact throw or on the 40 trials: the catch time re-chosen within +-0.06 s of the kept one
(steps of 10 ms, 8 evaluations, 9 failing throws, with either P2: none feasible); with the plain
quintic P2, 8 instead of 4 warm evaluations (12 of 40, no change) and the warm re-plan using the
whole ``margin`` instead of half (13 of 40, one throw). A cold choice of the catch point in flight (tried: after a failed warm
re-plan, or when the P3 region at the kept catch point is empty) finds no candidate whose
approach fits the joint speeds from the in-flight start (the switch 0.275 s or later after the
release, against 0.25 s from rest for the plans above): 15 of 20 "unreachable", 2 caught; with
the in-flight estimates of 7 failing throws, cold plans from the nominal's state 0.1 s after
each of the first four attempts succeed for 2 of the throws, all but one by the repair (modelled
0.57-0.99 s, beyond any warm budget; the one 38 ms). At the first in-flight attempt (t = 0.2 s, the switch at 0.3 s; seeds 11, 13, 17, 21, 22,
whose exact-throw plans from rest at 0.25 s succeed) the estimate's standard deviations along the
path are 12 mm and 22 mm/s, the P3 region at the kept catch point has 0-5 points, a cold plan from
the nominal plan's state at the switch succeeds for 2 of the 5 and only by the SNOPT repair
(beyond a warm budget), and so does the cold plan for the exact throw from there: the later start
alone loses 3 of the 5. What binds in flight is the approach time left after the first usable
estimate (and its uncertainty), not P3 or P4.

``ArmCatchPlanner`` is the in-flight loop (LeafSystem): periodic re-plans from the estimate,
latency modelled as in the 2-D online loop (``SolveTimeModel``), the plan in abstract state.
"""
from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, JointActuatorIndex, JointIndex, MultibodyForces, SpatialInertia
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolutionResult
from pydrake.systems.framework import Context, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from systems.catching import zeno
from systems.catching.ballistic3d import (
    ESTIMATE3D_SIZE,
    GRAVITY,
    Estimate3D,
    flight_state,
    propagate_covariance,
    unpack_estimate,
)
from systems.catching.catch_box import CatchBox3D, add_catch_box
from systems.catching.joint_path import polynomial_eval, quintic_coefficients, quintic_eval
from systems.catching.online_planner import SolveTimeModel
from systems.catching.planner import kappa_cost, status_text
from systems.common.failures import PLANNER, UNREACHABLE
from systems.common.models import add_model
from systems.common.solvers import SOLVERS, solve_with_fallback
from systems.common.validation import check_fields, require_range
from systems.elastic.arm import LWR_TORQUE_LIMITS

_log = logging.getLogger(__name__)

#: The LWR model of the planner.
ARM_MODEL = "lwr3_7dof.urdf"
NQ = 7
#: Joint acceleration limits [rad/s^2] (not in the LWR datasheet or the urdf; our choice: a bound
#: that keeps the reflected motor inertia's torque and the joint springs' deflection moderate).
ACCELERATION_LIMITS = (30.0, 30.0, 30.0, 30.0, 40.0, 40.0, 40.0)
#: The ready posture of the LWR (the one source: the scene of ``diagrams.catching.arm3d`` waits in
#: it): the box's resting point at that module's nominal arrival point (0.1, 0.6, 1.35) m, its
#: normal against the nominal arrival velocity (4.61 m/s, 48.3 deg below the horizontal), and of
#: the inverse kinematics solutions there (200 seeds) the one whose box can run fastest along the
#: path (``ArmModel.speed_capacity``: 2.15 m/s; joint-limit margin 0.43 rad): the default rest
#: posture and a seed of the catch inverse kinematics.
READY_POSTURE = (-2.189961, -1.625835, 2.014412, -1.346407, 1.939803, -1.662417, -1.265755)
#: Half-width of the relative acceleration band [m/s^2] of the arm's plans (module docstring,
#: "What the LWR can catch": with Table I's 10 m/s^2 no P3 exists within the LWR's box speeds for
#: the throws arriving at 4.4-4.9 m/s; with 5 m/s^2 it does). Not a bound on the tracking: in the
#: nominal trial the realised n . (a_P - g) of the flexible-joint arm under joint impedance spans
#: 11.1-27.5 m/s^2 in P3 around the planned 20.3 (1 ms box poses, differentiated twice, impacts
#: included); UZAS (20) still holds for that band and the simulated ball rests 0.12 s into P3,
#: within the planned Zeno bound of 0.23 s. So the value is a planning choice, not a tracking
#: bound: the Zeno bound (27)-(28) of the realised band (gamma_min 11.1, gamma_max 27.5) at the
#: nominal plan's impact (nu0 = -2.78 m/s, h0 = 0.01 m) is 0.35 s, beyond its t_f = 0.25 s. A narrower band (3 m/s^2) catches more
#: of the human-like spread (module docstring) but departs further from what the arm tracks: not
#: used.
DELTA_GAMMA = 5.0
#: The least relative normal acceleration in P4 [m/s^2] (the arm's; the 2-D phases hold 4: a
#: braking box running back up the path keeps less pressure, 2 m/s^2 = 0.2 g keeps the ball on
#: the bottom with margin for the tracking error).
GAMMA_MIN_P4 = 2.0
#: Decision variables of the program (42).
VARIABLES = ("gamma", "t_f", "nu0", "T4")


@dataclass(frozen=True)
class ArmPlannerParams:
    """Settings of the arm catch planner (module docstring); SI units.

    Attributes:
        box: the catching box (``CatchBox3D``: geometry, rho, ball radius, pose on the hand).
        delta_gamma: half-width of the relative acceleration band [m/s^2] (Table I: 10).
        gamma_bounds: (lower, upper) bound of gamma [m/s^2] (Table II: 15, 45).
        t_f_bounds: (lower, upper) bound of the P3 duration [s] (Table II: 0.05, 0.25).
        T4_bounds: (lower, upper) bound of the P4 duration [s] (the braking and the settle; the
            lower bound exceeds ``p4_settle``).
        p4_braking: the structured search's P4 durations, as fractions in (0, 1] of the largest
            braking along the path the pressing bound allows (``_Problem.p4_durations``).
        p4_ramp: duration [s] of the linear ramps of the path acceleration at the start and the end
            of P4's braking (``_Problem.p4_profile``); p4_steps: integration steps of the braking
            (each a constraint instant and a knot of the returned spline), integer >= 6;
            p4_settle: duration [s] of the minimum-jerk settle to rest after the braking;
            p4_upright: the braking turns the box normal towards n + p4_upright z (>= 0).
        h0: distance of the ball ahead of its resting point at the start of P3 [m] (x1(0)).
        min_approach: least P2 duration [s]; min_height: lowest catch point (world z) [m].
        candidates: catch times tried on the predicted path (grid), integer >= 2.
        p3_steps: integration steps of P3 (each a constraint instant), integer >= 2;
        phase_samples: constraint instants of P2 and P4; spline_step: sample spacing of the
            returned trajectory in P2 and P4 [s]; check_rate: samples per second of the dense
            check of the returned plan (``check_plan``).
        margin: fraction by which the program shrinks every limit, in [0, 0.5).
        tracking_tolerance: largest distance of P from the path in P3 [m].
        normal_tolerance_deg: largest angle between n and -e in P3 [deg].
        gamma_min_p4: least relative normal acceleration in P4 [m/s^2] (the 2-D phases' 4).
        sigmas: the estimate's uncertainty box (+- sigmas standard deviations) of x(0).
        max_position_sigma: largest standard deviation [m] of the predicted catch point for which
            a plan is made (else the current plan stays).
        acceleration_limits: joint acceleration limits [rad/s^2] (7).
        rest: the arm's rest posture [rad] (7; the start of the first plan when no arm state is
            given, and the output before any plan).
        catch_seeds: further seeds (7 joint angles each) of the catch inverse kinematics (after the
            start state and ``rest``): e.g. the posture of the expected catch.
        solver: "snopt" or "ipopt" (tried first); cold_iterations / warm_iterations: iteration
            limit of each solver for a cold plan / a warm re-plan; repair_gradients: the most
            gradient evaluations of one repair (SNOPT's line searches evaluate gradients too, up
            to twice per major iteration: a bound on the work, module docstring "Solving"),
            integer >= 1.
        proximity: weight of the distance to the warm start in the cost.
    """

    box: CatchBox3D = field(default_factory=CatchBox3D)
    delta_gamma: float = DELTA_GAMMA
    gamma_bounds: tuple[float, float] = (6.6, 45.0)
    t_f_bounds: tuple[float, float] = (0.05, 0.25)
    T4_bounds: tuple[float, float] = (0.25, 1.0)
    p4_braking: tuple[float, ...] = (0.8, 0.6, 0.45)
    p4_ramp: float = 0.04
    p4_steps: int = 14
    p4_settle: float = 0.1
    p4_upright: float = 1.0
    h0: float = 0.01
    min_approach: float = 0.1
    min_height: float = 0.5
    candidates: int = 24
    p3_steps: int = 16
    phase_samples: int = 12
    spline_step: float = 0.005
    check_rate: float = 1000.0
    margin: float = 0.05
    tracking_tolerance: float = 0.002
    normal_tolerance_deg: float = 2.0
    gamma_min_p4: float = GAMMA_MIN_P4
    sigmas: float = 2.0
    max_position_sigma: float = 0.02
    acceleration_limits: tuple[float, ...] = ACCELERATION_LIMITS
    rest: tuple[float, ...] = READY_POSTURE
    catch_seeds: tuple[tuple[float, ...], ...] = ()
    solver: str = "snopt"
    catch_tries: int = 3
    cold_evaluations: int = 8
    warm_evaluations: int = 4
    cold_iterations: int = 10
    warm_iterations: int = 0
    repair_gradients: int = 14
    proximity: float = 1e-3

    def __post_init__(self) -> None:
        check_fields(self)
        if not isinstance(self.box, CatchBox3D):
            raise ValueError(f"ArmPlannerParams.box must be a CatchBox3D, got {type(self.box).__name__}")
        require_range("ArmPlannerParams.delta_gamma", self.delta_gamma, 0.0, None)
        for name in ("gamma_bounds", "t_f_bounds", "T4_bounds"):
            lo, hi = getattr(self, name)
            if not (len(getattr(self, name)) == 2 and 0.0 < lo <= hi):
                raise ValueError(f"ArmPlannerParams.{name} = {getattr(self, name)!r} must be (lower, upper) "
                                 "with 0 < lower <= upper")
        rho2 = self.box.rho ** 2
        uzas = self.delta_gamma * (1 + rho2) / (1 - rho2)
        if self.gamma_bounds[0] <= uzas:
            raise ValueError(f"ArmPlannerParams.gamma_bounds = {self.gamma_bounds!r}: the lower bound must exceed "
                             f"{uzas:.4g} m/s^2, where (20) rho^2 < gamma_min / gamma_max holds for delta_gamma = "
                             f"{self.delta_gamma} and rho = {self.box.rho}")
        require_range("ArmPlannerParams.h0", self.h0, 0.0, self.box.wall_height - self.box.ball_radius,
                      hi_name="box.wall_height - box.ball_radius")
        for name in ("p4_ramp", "p4_settle", "p4_upright"):
            require_range(f"ArmPlannerParams.{name}", getattr(self, name), 0.0, None, lo_open=name != "p4_upright")
        if not (len(self.p4_braking) >= 1 and all(0.0 < float(f) <= 1.0 for f in self.p4_braking)):
            raise ValueError(f"ArmPlannerParams.p4_braking = {self.p4_braking!r} must be one or more fractions in (0, 1]")
        if self.p4_steps < 6:
            raise ValueError(f"ArmPlannerParams.p4_steps = {self.p4_steps!r} must be >= 6")
        if self.T4_bounds[0] <= self.p4_settle + self.p4_ramp:
            raise ValueError(f"ArmPlannerParams.T4_bounds = {self.T4_bounds!r}: the lower bound must exceed p4_settle + "
                             f"p4_ramp = {self.p4_settle + self.p4_ramp:.4g} s (P4 brakes, then settles)")
        for name in ("min_approach", "spline_step", "check_rate", "tracking_tolerance", "normal_tolerance_deg", "gamma_min_p4",
                     "sigmas", "max_position_sigma", "proximity"):
            require_range(f"ArmPlannerParams.{name}", getattr(self, name), 0.0, None,
                          lo_open=name not in ("sigmas", "proximity"))
        require_range("ArmPlannerParams.min_height", self.min_height)
        require_range("ArmPlannerParams.margin", self.margin, 0.0, 0.5, hi_open=True)
        if self.candidates < 2:
            raise ValueError(f"ArmPlannerParams.candidates = {self.candidates!r} must be >= 2")
        if self.p3_steps < 2:
            raise ValueError(f"ArmPlannerParams.p3_steps = {self.p3_steps!r} must be >= 2")
        if self.phase_samples < 3:
            raise ValueError(f"ArmPlannerParams.phase_samples = {self.phase_samples!r} must be >= 3")
        for name in ("catch_tries", "cold_evaluations", "warm_evaluations", "repair_gradients"):
            if getattr(self, name) < 1:
                raise ValueError(f"ArmPlannerParams.{name} = {getattr(self, name)!r} must be >= 1")
        for name in ("cold_iterations", "warm_iterations"):
            if getattr(self, name) < 0:
                raise ValueError(f"ArmPlannerParams.{name} = {getattr(self, name)!r} must be >= 0")
        if len(self.acceleration_limits) != NQ or min(self.acceleration_limits) <= 0:
            raise ValueError(f"ArmPlannerParams.acceleration_limits = {self.acceleration_limits!r} must be "
                             f"{NQ} positive values [rad/s^2]")
        for q in self.catch_seeds:
            if len(q) != NQ or not all(math.isfinite(float(x)) for x in q):
                raise ValueError(f"ArmPlannerParams.catch_seeds: {q!r} must be {NQ} finite joint angles [rad]")
        if len(self.rest) != NQ:
            raise ValueError(f"ArmPlannerParams.rest = {self.rest!r} must have {NQ} joint angles [rad]")
        if self.solver not in SOLVERS:
            raise ValueError(f"ArmPlannerParams.solver = {self.solver!r} is not one of {SOLVERS}")

    def with_(self, **changes: Any) -> ArmPlannerParams:
        return replace(self, **changes)


@dataclass(frozen=True)
class ArmCatchPlan:
    """One plan of ``plan_arm_catch``.

    ``success``: a plan within every limit (checked densely, ``check_plan``); ``failure``: None,
    ``"unreachable"`` or ``"planner"``; ``status``: the solver's result code (or why no program
    was solved) and ``solver``; ``violated_constraints``: names with their largest excess;
    ``t_catch`` [s] and ``p_catch`` (3) [m]: the start of P3 and the ball's resting point P there
    (on the predicted path); ``trajectory``: q(t) over [t_start, t_end] (a cubic spline with
    continuous second derivatives; None when no plan was made); ``phase_times``: {"P2": (t0, t1),
    "P3": ..., "P4": ...}; ``gamma``, ``gamma_min``, ``gamma_max`` [m/s^2], ``t_f`` [s], ``nu0``
    [m/s] (x2(0)), ``h0`` [m] (x1(0)), ``T4`` [s] (P4: the braking and the settle), ``zeno_time_max`` [s] ((27) at the worst corner),
    ``objective`` (kappa gamma_min t_f), ``q_catch`` (7): the P3 start posture; the work of the
    solve (``gradient_evaluations``, ``value_evaluations``: the base of the modelled latency) and
    ``estimate_time`` (t_ref of the estimate planned for)."""

    success: bool
    failure: str | None
    status: str
    solver: str = ""
    violated_constraints: tuple[str, ...] = ()
    t_catch: float = math.nan
    p_catch: NDArray[np.float64] = field(default_factory=lambda: np.full(3, np.nan))
    trajectory: PiecewisePolynomial | None = None
    phase_times: dict = field(default_factory=dict)
    gamma: float = math.nan
    gamma_min: float = math.nan
    gamma_max: float = math.nan
    t_f: float = math.nan
    nu0: float = math.nan
    h0: float = math.nan
    T4: float = math.nan
    zeno_time_max: float = math.nan
    objective: float = math.nan
    q_catch: NDArray[np.float64] = field(default_factory=lambda: np.full(NQ, np.nan))
    gradient_evaluations: int = 0
    value_evaluations: int = 0
    estimate_time: float = math.nan

    @property
    def t_start(self) -> float:
        return self.phase_times["P2"][0] if self.phase_times else math.nan

    @property
    def t_end(self) -> float:
        return self.phase_times["P4"][1] if self.phase_times else math.nan

    def state(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(q, qdot, qddot) of the plan at t (held at the ends: at rest after P4)."""
        if self.trajectory is None:
            raise ValueError("this plan has no trajectory (success is False)")
        tt = min(max(float(t), self.t_start), self.t_end)
        q = self.trajectory.value(tt).ravel()
        if float(t) > self.t_end or float(t) < self.t_start:
            return q, np.zeros(NQ), np.zeros(NQ)
        return q, self.trajectory.EvalDerivative(tt, 1).ravel(), self.trajectory.EvalDerivative(tt, 2).ravel()


class _ChainDynamics:
    """The plant's inverse dynamics (35) and the relative normal acceleration n . (a_P - g) of the
    box point, vectorised over N samples (numpy over the samples at once, one pass of the
    recursive Newton-Euler algorithm): the dense check and the program's rows need them at
    hundreds of instants, where one ``CalcInverseDynamics`` call per sample costs about 18 us
    and one ``normal_acceleration`` call 30 us. The kinematic tree, joint axes, fixed frames and
    spatial inertias are read from the finalised ``MultibodyPlant`` (not from the urdf): the
    same model, so the results equal the plant's to rounding (tested against
    ``CalcInverseDynamics`` and ``normal_acceleration``). Gravity enters as the world's
    acceleration -g (so tau = M(q) a + C(q, v) v - tau_g(q) and a_P - g come out of one pass).
    ``build`` returns None for a plant it does not cover (a joint other than revolute or weld,
    joint damping, reflected rotor inertia, a force element other than gravity): the caller then
    uses the plant's per-sample calls."""

    def __init__(self, bodies: list, gravity: NDArray[np.float64], nv: int, hand: int, p_HP: NDArray[np.float64],
                 n_H: NDArray[np.float64]):
        # the moving bodies (welded bodies merged into them) in topological order, each in the
        # frame of its joint turned so that z is the axis: (parent slot, R_PF, p_PF, velocity
        # index, mass, com, rotational inertia about the joint's origin); slot 0 is the world
        self.bodies, self.g, self.nv, self.hand, self.p_HP, self.n_H = bodies, gravity, nv, hand, p_HP, n_H

    @classmethod
    def build(cls, plant: MultibodyPlant, frame: Any, p_HP: NDArray[np.float64],
              n_H: NDArray[np.float64]) -> _ChainDynamics | None:
        if plant.num_force_elements() != 1 or plant.num_velocities() != plant.num_positions():
            return None
        for i in range(plant.num_actuators()):
            if plant.get_joint_actuator(JointActuatorIndex(i)).default_reflected_inertia() != 0.0:
                return None
        joints = {}
        for i in range(plant.num_joints()):
            j = plant.get_joint(JointIndex(i))
            if j.type_name() not in ("revolute", "weld"):
                return None
            if j.num_velocities() and np.any(np.asarray(j.default_damping_vector()) != 0.0):
                return None
            joints[int(j.child_body().index())] = j
        world = int(plant.world_body().index())
        # a body welded to its parent joins the parent's slot (its inertia added there): each slot
        # is one moving body of the recursion; where[b] = (slot, X_SB, the pose of b in the slot)
        where = {world: (0, RigidTransform())}
        inertia: list = [SpatialInertia.Zero()]
        rows: list = []           # per moving slot: (parent slot, X_SF' (z the axis), velocity index)
        frontier = [world]
        while frontier:
            parent = frontier.pop(0)
            for child, j in sorted(joints.items()):
                if int(j.parent_body().index()) != parent or child in where:
                    continue
                ps, X_SP = where[parent]
                X_SF = X_SP.multiply(j.frame_on_parent().GetFixedPoseInBodyFrame())
                X_MB = j.frame_on_child().GetFixedPoseInBodyFrame().inverse()
                if j.type_name() == "weld":
                    where[child] = (ps, X_SF.multiply(j.X_FM()).multiply(X_MB))
                else:
                    # the slot's frame is the joint's child frame M turned by R_a, whose z is the
                    # joint axis (X_F'M'(q) = R_z(q), F' = F R_a): its origin is the joint's, its z
                    # the axis (so the recursion rotates two columns and has no offset)
                    R_a = RotationMatrix.MakeFromOneVector(np.asarray(j.revolute_axis(), float), 2)
                    rows.append((ps, X_SF.multiply(RigidTransform(R_a)), int(j.velocity_start())))
                    inertia.append(SpatialInertia.Zero())
                    where[child] = (len(rows), RigidTransform(R_a.inverse()).multiply(X_MB))
                slot, X_SB = where[child]
                M_BBo_B = plant.get_body(j.child_body().index()).default_spatial_inertia()
                # the body's inertia about the slot's origin, in the slot's frame
                inertia[slot] += M_BBo_B.ReExpress(X_SB.rotation()).Shift(-X_SB.translation())
                frontier.append(child)
        if len(where) != plant.num_bodies():
            return None
        bodies = []
        for k, (ps, X_SF, index) in enumerate(rows, start=1):
            M = inertia[k]
            bodies.append((ps, X_SF.rotation().matrix(), X_SF.translation(), index, float(M.get_mass()),
                           np.asarray(M.get_com(), float), M.CalcRotationalInertia().CopyToFullMatrix3()))
        if not frame.GetFixedPoseInBodyFrame().IsExactlyIdentity():
            return None
        hand, X_SH = where[int(frame.body().index())]
        p_HP = X_SH.multiply(np.asarray(p_HP, float))
        n_H = X_SH.rotation().multiply(np.asarray(n_H, float))
        g = np.asarray(plant.gravity_field().gravity_vector(), float)
        return cls(bodies, g, plant.num_velocities(), hand, p_HP, n_H)

    def evaluate(self, Q: ArrayLike, V: ArrayLike, A: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(tau (N x nv), gamma (N,)) at the N samples (rows of Q, V, A): tau = M(q) a + C(q, v) v
        - tau_g(q) of (35) and n . (a_P - g) of the box point P."""
        Q, V, A = (np.atleast_2d(np.asarray(x, float)) for x in (Q, V, A))
        N = Q.shape[0]

        def cross(a, b):        # row-wise a x b of (N, 3) arrays
            a0, a1, a2, b0, b1, b2 = a[:, 0], a[:, 1], a[:, 2], b[:, 0], b[:, 1], b[:, 2]
            return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=1)

        def rmul(R, C):         # R C for (N, 3, 3) R and a constant 3 x 3 C (one matrix product)
            return (R.reshape(3 * N, 3) @ C).reshape(N, 3, 3)

        def rvec(R, x):         # R x for (N, 3, 3) R and (N, 3) or constant (3,) x
            return (R.reshape(3 * N, 3) @ x).reshape(N, 3) if x.ndim == 1 else np.einsum("nij,nj->ni", R, x)

        R = [np.broadcast_to(np.eye(3), (N, 3, 3)).copy()]
        p = [np.zeros((N, 3))]
        w = [np.zeros((N, 3))]
        al = [np.zeros((N, 3))]
        acc = [np.broadcast_to(-self.g, (N, 3)).copy()]      # gravity as the world's acceleration
        kW = []
        for (par, R_PF, p_PF, index, _, _, _) in self.bodies:
            R_WF = rmul(R[par], R_PF)
            r_PF = rvec(R[par], p_PF)
            wp, alp = w[par], al[par]
            k = R_WF[:, :, 2]                                      # the joint axis (z of F')
            s, c = np.sin(Q[:, index])[:, None], np.cos(Q[:, index])[:, None]
            F0, F1 = R_WF[:, :, 0], R_WF[:, :, 1]
            R_WF[:, :, 0], R_WF[:, :, 1] = c * F0 + s * F1, c * F1 - s * F0     # R_WF R_z(q)
            wj = k * V[:, index, None]
            R.append(R_WF)
            p.append(p[par] + r_PF)
            w.append(wp + wj)
            al.append(alp + k * A[:, index, None] + cross(wp, wj))
            acc.append(acc[par] + cross(alp, r_PF) + cross(wp, cross(wp, r_PF)))
            kW.append(k.copy())
        # the backward pass: each body's inertial force and moment about its joint's origin,
        # accumulated towards the root; the joint torque is the moment's component along the axis
        n_b = len(self.bodies)
        f = [np.zeros((N, 3)) for _ in range(n_b + 1)]
        mo = [np.zeros((N, 3)) for _ in range(n_b + 1)]
        tau = np.zeros((N, self.nv))
        for i in range(n_b, 0, -1):
            par, _, _, index, m, com, I_B = self.bodies[i - 1]
            Rb, wi, ai = R[i], w[i], al[i]
            c = rvec(Rb, com)
            # I_W x = R_B I_B R_B^T x (I_B about the body origin, in B)
            Iw_w = rvec(Rb, np.einsum("nji,nj->ni", Rb, wi) @ I_B.T)
            Iw_a = rvec(Rb, np.einsum("nji,nj->ni", Rb, ai) @ I_B.T)
            f[i] = f[i] + m * (acc[i] + cross(ai, c) + cross(wi, cross(wi, c)))
            mo[i] = mo[i] + Iw_a + cross(wi, Iw_w) + m * cross(c, acc[i])
            tau[:, index] = np.einsum("ni,ni->n", kW[i - 1], mo[i])
            f[par] = f[par] + f[i]
            mo[par] = mo[par] + mo[i] + cross(p[i] - p[par], f[i])
        h = self.hand
        Rh = R[h]
        r = rvec(Rh, self.p_HP)
        a_P = acc[h] + cross(al[h], r) + cross(w[h], cross(w[h], r))    # a_P - g (the world's -g)
        gamma = np.einsum("ni,ni->n", rvec(Rh, self.n_H), a_P)
        return tau, gamma

class ArmModel:
    """The rigid LWR with the box on its hand (the planner's plant) and the kinematic quantities
    of the box's resting point P and normal n."""

    def __init__(self, box: CatchBox3D | None = None):
        self.box = box or CatchBox3D()
        plant = MultibodyPlant(0.0)
        instance = add_model(plant, ARM_MODEL)[0]
        b = self.box
        add_catch_box(plant, b)     # the one box body of the scene (``catch_box.add_catch_box``)
        hand = plant.GetBodyByName(b.body, instance)
        plant.Finalize()
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.forces = MultibodyForces(plant)
        self.frame = hand.body_frame()
        X_HB = b.X_HB()
        self.p_HP = X_HB.multiply(np.array([0.0, 0.0, b.ball_radius]))
        self.n_H = b.normal_in_body()
        self.q_lower = plant.GetPositionLowerLimits()
        self.q_upper = plant.GetPositionUpperLimits()
        self.v_max = plant.GetVelocityUpperLimits()
        self.tau_max = np.asarray(LWR_TORQUE_LIMITS, float)
        self.shoulder = plant.CalcRelativeTransform(
            self.context, plant.world_frame(), plant.GetBodyByName("link2").body_frame()).translation()
        # the spherical wrist: joints 5-7 intersect at the origin of link6's joint (W); P lies
        # ``wrist_offset`` along the tool axis (= n for the default mounting) beyond W, and |W - S|
        # (S the shoulder, joint 2) ranges over the elbow's (joint 4) angles
        W = lambda q: plant.CalcRelativeTransform(self.context, plant.world_frame(),  # noqa: E731
                                                  plant.GetBodyByName("link6").body_frame()).translation()
        q0 = np.zeros(NQ)
        plant.SetPositions(self.context, q0)
        P0, n0 = self.pose(q0)
        self.wrist_offset = float(np.linalg.norm(P0 - W(q0)))
        self.tool_is_normal = bool(np.allclose(np.cross(P0 - W(q0), n0), 0.0, atol=1e-9))
        radii = []
        for q4 in (0.0, float(self.q_upper[3])):
            q = q0.copy()
            q[3] = q4
            plant.SetPositions(self.context, q)
            radii.append(float(np.linalg.norm(W(q) - self.shoulder)))
        self.reach_range = (min(radii), max(radii))
        self.chain = _ChainDynamics.build(plant, self.frame, self.p_HP, self.n_H)

    def within_reach(self, P: ArrayLike, n: ArrayLike) -> bool:
        """The cheap reachability test: the wrist centre of the box pose (P, n) within the shell of
        radii the elbow allows around the shoulder (exact for the position; orientation and the
        other joint limits are left to the inverse kinematics). True when the mounting does not
        put P on the tool axis (no shortcut then)."""
        if not self.tool_is_normal:
            return True
        d = float(np.linalg.norm(np.asarray(P) - self.wrist_offset * np.asarray(n) - self.shoulder))
        return self.reach_range[0] - 1e-9 <= d <= self.reach_range[1] + 1e-9

    def pose(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(P, n) in the world for the joint angles q."""
        self.plant.SetPositions(self.context, np.asarray(q, float))
        X = self.plant.CalcRelativeTransform(self.context, self.plant.world_frame(), self.frame)
        return X.multiply(self.p_HP), X.rotation().multiply(self.n_H)

    def kinematics(self, q: ArrayLike, v: ArrayLike) -> tuple:
        """(P, n, J (6 x 7: rows angular, translational of P), bias (6): Jdot v)."""
        plant, ctx, W = self.plant, self.context, self.plant.world_frame()
        plant.SetPositionsAndVelocities(ctx, np.concatenate([q, v]))
        X = plant.CalcRelativeTransform(ctx, W, self.frame)
        J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self.frame, self.p_HP, W, W)
        A = plant.CalcBiasSpatialAcceleration(ctx, JacobianWrtVariable.kV, self.frame, self.p_HP, W, W)
        R = X.rotation().matrix()
        return X.translation() + R @ self.p_HP, R @ self.n_H, J, A.get_coeffs()

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> NDArray[np.float64]:
        """tau = M(q) a + C(q, v) v - tau_g(q) of (35) (``CalcInverseDynamics``, gravity included)."""
        self.plant.SetPositionsAndVelocities(self.context, np.concatenate([q, v]))
        self.plant.CalcForceElementsContribution(self.context, self.forces)
        out: NDArray[np.float64] = self.plant.CalcInverseDynamics(self.context, np.asarray(a, float), self.forces)
        return out

    def dynamics(self, Q: ArrayLike, V: ArrayLike, A: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(tau (N x 7), gamma (N,)) at N samples (rows of Q, V, A): the inverse dynamics (35)
        (``inverse_dynamics``) and n . (a_P - g) (``normal_acceleration``) at once, vectorised over
        the samples (``_ChainDynamics``; the plant's per-sample calls where it does not apply)."""
        Q, V, A = (np.atleast_2d(np.asarray(x, float)) for x in (Q, V, A))
        if self.chain is not None:
            return self.chain.evaluate(Q, V, A)
        tau = np.array([self.inverse_dynamics(*x) for x in zip(Q, V, A)]).reshape(-1, NQ)
        return tau, np.array([self.normal_acceleration(*x) for x in zip(Q, V, A)])

    def normal_acceleration(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> float:
        """gamma = n . (a_P - g): the relative normal acceleration of a ball resting at P (the
        translational Jacobian and bias of P only: half the cost of ``kinematics``)."""
        plant, ctx, W, F = self.plant, self.context, self.plant.world_frame(), self.frame
        plant.SetPositionsAndVelocities(ctx, np.concatenate([np.asarray(q, float), np.asarray(v, float)]))
        n = plant.CalcRelativeRotationMatrix(ctx, W, F).matrix() @ self.n_H
        Jv = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, F, self.p_HP, W, W)
        bias = plant.CalcBiasTranslationalAcceleration(ctx, JacobianWrtVariable.kV, F, self.p_HP, W, W).ravel()
        return float(n @ (Jv @ np.asarray(a, float) + bias - GRAVITY))

    def path_velocity(self, q: ArrayLike, e: ArrayLike) -> NDArray[np.float64]:
        """The joint velocity [rad/s] that moves the box point along e at 1 m/s, normal held: the
        joint velocity of the 5-D task of least norm weighted by the joint speed limits."""
        _, n, J, _ = self.kinematics(np.asarray(q, float), np.zeros(NQ))
        A, _ = _Problem._task_rows(J, n)
        W = self.v_max ** 2
        out: NDArray[np.float64] = W * (A.T @ np.linalg.solve((A * W) @ A.T, np.concatenate(
            [np.asarray(e, float), np.zeros(2)])))
        return out

    def speed_capacity(self, q: ArrayLike, e: ArrayLike) -> float:
        """The largest speed [m/s] of the box point along e, normal held, within the joint speed
        limits (``path_velocity`` scaled to the first limit)."""
        u = self.path_velocity(q, e)
        return float(1.0 / max(np.max(np.abs(u) / self.v_max), 1e-12))

    def inverse_kinematics(self, P: ArrayLike, n: ArrayLike, seed: ArrayLike, *, iterations: int = 60,
                           tol: float = 1e-5) -> tuple[NDArray[np.float64], bool]:
        """Joint angles within the limits that put the box point at P with normal n (damped least
        squares from ``seed``, the rotation about n left free); (q, converged)."""
        q = np.clip(np.asarray(seed, float).copy(), self.q_lower, self.q_upper)
        P, n = np.asarray(P, float), np.asarray(n, float)
        lam = 1e-3
        history: list[float] = []
        for _ in range(iterations):
            p, nn, J, _ = self.kinematics(q, np.zeros(NQ))
            e_p = P - p
            e_r = _cross(nn, n)
            err = np.concatenate([e_r, e_p])
            if np.linalg.norm(e_p) < tol and np.linalg.norm(e_r) < tol:
                return q, True
            history.append(float(np.linalg.norm(err)))
            if len(history) > 6 and history[-1] > 0.9 * history[-6]:
                break   # stuck (at a joint limit or out of reach)
            dq = J.T @ np.linalg.solve(J @ J.T + lam * np.eye(6), err)
            q = np.clip(q + dq, self.q_lower, self.q_upper)
        p, nn = self.pose(q)
        return q, bool(np.linalg.norm(P - p) < 10 * tol and np.linalg.norm(_cross(nn, n)) < 10 * tol)


@functools.lru_cache(maxsize=4)
def arm_model(box: CatchBox3D = CatchBox3D()) -> ArmModel:
    """The planner's ``ArmModel`` for ``box`` (built once per box: the plant is read-only after)."""
    return ArmModel(box)


# ---- the ball's path and the box point's motion on it, (9)-(18) in 3-D -------------------------
def _unit(v):
    return v / math.sqrt(float(v @ v))


def _cross(a, b):
    """a x b of two 3-vectors (numpy's cross costs ten times as much for one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class _Path:
    """The predicted path p_b(tau) of the estimate and the path frame quantities at tau."""

    def __init__(self, x_ref: NDArray[np.float64], t_ref: float):
        self.x, self.t_ref = np.asarray(x_ref, float), float(t_ref)

    def at(self, tau: float):
        dt = tau - self.t_ref
        p = self.x[:3] + self.x[3:] * dt + 0.5 * GRAVITY * dt * dt
        v = self.x[3:] + GRAVITY * dt
        return p, v

    def speed(self, tau: float) -> float:
        dt = tau - self.t_ref
        vx, vy, vz = self.x[3], self.x[4], self.x[5] + GRAVITY[2] * dt
        return math.sqrt(vx * vx + vy * vy + vz * vz)

    def gravity_along(self, tau: float) -> float:
        """gamma_O of (15): the path component g . e of gravity at path time tau."""
        dt = tau - self.t_ref
        return GRAVITY[2] * (self.x[5] + GRAVITY[2] * dt) / self.speed(tau)

    def box_target(self, tau: float, nu: float, nudot: float):
        """Target of P and n for the box point at path time tau moving with speed nu (accel nudot):
        (p, pdot, pddot, n, ndot, nddot, taudot)."""
        p, v = self.at(tau)
        s = math.sqrt(float(v @ v))       # |v| (as numpy's norm computes it)
        e = v / s
        ge = float(GRAVITY @ e)
        e1 = (GRAVITY - ge * e) / s                        # de/dtau
        ge1 = float(GRAVITY @ e1)
        e2 = (-ge1 * e - 2.0 * ge * e1) / s                 # d2e/dtau2
        taud = nu / s
        taudd = (nudot * s - nu * ge * taud) / (s * s)
        pd = nu * e
        pdd = nudot * e + nu * taud * e1
        return p, pd, pdd, -e, -e1 * taud, -(e2 * taud * taud + e1 * taudd), taud


# ---- the program --------------------------------------------------------------------------------
@dataclass
class _Start:
    t: float
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]


class _Problem:
    """Evaluation of one plan's motion and constraints for z = [gamma, t_f, nu0, T4]."""

    KP, KD, KN, DN = 2500.0, 100.0, 25.0, 10.0     # task feedback; null-space pull and damping
    #: P4's task feedback (critically damped at 20 rad/s: its steps are up to 30 ms, stable there;
    #: the feed-forward is exact, the feedback only holds the integration on the path)
    KP4, KD4 = 400.0, 40.0

    def __init__(self, model: ArmModel, params: ArmPlannerParams, path: _Path, start: _Start, t_c: float,
                 q_catch: NDArray[np.float64], sigma_s: float, sigma_v: float):
        self.m, self.s, self.path, self.start, self.t_c, self.q_catch = model, params, path, start, t_c, q_catch
        _, v_c = path.at(t_c)
        self.nu_O = float(np.linalg.norm(v_c))
        self.tau0 = t_c + params.h0 / self.nu_O            # P is h0 ahead of the ball at t_c
        self.sigma_s, self.sigma_v = sigma_s, sigma_v
        m = 1.0 - params.margin
        inset = params.margin * 0.05            # rad, of the joint range
        self.lim = dict(q_lo=model.q_lower + inset, q_hi=model.q_upper - inset, v=model.v_max * m, tau=model.tau_max * m,
                        a=np.asarray(params.acceleration_limits) * m)
        self.evaluations = 0
        self._cache: dict = {}
        self._last: tuple | None = None
        self._approach: dict = {}

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The bounds (lower, upper) of z = [gamma, t_f, nu0, T4]."""
        s = self.s
        return (np.array([s.gamma_bounds[0], s.t_f_bounds[0], -self.nu_O, s.T4_bounds[0]]),
                np.array([s.gamma_bounds[1], s.t_f_bounds[1], 0.0, s.T4_bounds[1]]))

    # -- P3 motion ---------------------------------------------------------------------------
    def p3(self, gamma: float, t_f: float, nu0: float) -> dict:
        """The P3 joint motion for (gamma, t_f, nu0): ``p3_steps`` semi-implicit Euler steps of the
        acceleration-resolved inverse kinematics (module docstring), samples at every step; (17)
        with the constant gamma: nu_E' = gamma_O(tau) - gamma."""
        key = (gamma, t_f, nu0)
        if key in self._cache:
            return self._cache[key]
        if len(self._cache) > 64:
            self._cache.clear()
        path = self.path
        n_steps = self.s.p3_steps
        h = t_f / n_steps
        tau, nu = self.tau0, self.nu_O + nu0
        q = self.q_catch.copy()
        # start velocity: the minimum-norm joint speed of the task velocity
        try:
            v = self._task_velocity(q, tau, nu, path.gravity_along(tau) - gamma)
            singular = False
        except np.linalg.LinAlgError:      # a singular task Jacobian at the catch posture
            v, singular = np.zeros(NQ), True
        out = self._track(q, v, tau, nu, np.full(n_steps, h), lambda t, tau_: path.gravity_along(tau_) - gamma,
                          singular=singular)
        out["t"] = self.t_c + h * np.arange(n_steps + 1)
        self._cache[key] = out
        return out

    def p3_start(self, gamma: float, nu0: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(qdot, qddot) at the start of P3 for (gamma, nu0) (the first sample of ``p3``, without
        integrating P3): the end state of the approach P2."""
        tau, nu = self.tau0, self.nu_O + nu0
        q = self.q_catch.copy()
        nud = lambda t, tau_: self.path.gravity_along(tau_) - gamma  # noqa: E731
        v = self._task_velocity(q, tau, nu, nud(0.0, tau))
        out = self._track(q, v, tau, nu, np.zeros(0), nud)
        return out["v"][0], out["a"][0]

    def _task_velocity(self, q, tau: float, nu: float, nudot: float) -> NDArray[np.float64]:
        """The joint velocity of least (speed-limit weighted) norm that moves P along the path at
        nu with the normal's rotation of the path (the 5-D task) at posture q."""
        m = self.m
        tgt = self.path.box_target(tau, nu, nudot)
        _, n, J, _ = m.kinematics(q, np.zeros(NQ))
        A, B = self._task_rows(J, n)
        W = m.v_max ** 2                                    # joint weights: each joint's speed limit
        w = _cross(tgt[3], tgt[4])                          # angular velocity of the normal
        out: NDArray[np.float64] = W * (A.T @ np.linalg.solve((A * W) @ A.T, np.concatenate([tgt[1], B @ w])))
        return out

    def _track(self, q, v, tau: float, nu: float, steps: NDArray[np.float64], nudot, *, singular: bool = False,
               tilt=None, null_pull=None, gains: tuple[float, float] | None = None, midpoint: bool = False) -> dict:
        """The box point P on the ball's path, the 1-D speed nu_E with nu_E' = nudot(t, tau) (t from
        the start of the motion, tau the path time), integrated from (q, v, tau, nu) by semi-implicit
        Euler steps of the durations ``steps`` of the acceleration-resolved inverse kinematics of the
        5-D task (P and n), with task feedback; RK4 of (17) in (nu_E, tau_E). The normal's target
        is -e(tau) (P3), or with ``tilt(t)`` = (c, c', c'') the unit vector along -e(tau) + c z (the
        box turning upright; P4). ``null_pull(t)``: the weight in [0, 1] of the null-space pull to the
        catch posture (None: 1, P3; P4 fades it out, leaving the damping: the redundant motion comes
        to rest). Samples at every step (t
        relative to the start), the end point's (tau, nu), ``diverged``. ``midpoint``: the feed-forward
        accelerations (of P and n) are those of the middle of each step (the step holds its
        acceleration constant: a ramp of nu_E' is then integrated without the lag of the left
        value, which the task feedback would correct with a transient; P4's ramps), the sample's
        position and velocity targets those of its start."""
        m, path = self.m, self.path
        W = m.v_max ** 2
        n_steps = len(steps)
        times = np.concatenate([[0.0], np.cumsum(steps)])
        N1 = n_steps + 1
        Q, V, Acc = np.empty((N1, NQ)), np.empty((N1, NQ)), np.empty((N1, NQ))
        P, PT, Nn, NT, AP = (np.empty((N1, 3)) for _ in range(5))
        KP, KD, KN, DN = self.KP, self.KD, self.KN, self.DN
        if gains is not None:
            KP, KD = gains
        z_up = np.array([0.0, 0.0, 1.0])
        diverged = False
        last = -1
        k = 0
        try:
            if singular:
                raise np.linalg.LinAlgError("singular task Jacobian")
            for k in range(N1):
                t = float(times[k])
                nud = nudot(t, tau)
                pt, pdt, pddt, nt, ndt, nddt, _ = path.box_target(tau, nu, nud)
                t_ff = t
                if midpoint and k < n_steps:
                    t_ff = t + 0.5 * float(steps[k])
                    nud_m = nudot(t_ff, tau)
                    mid = path.box_target(tau + 0.5 * float(steps[k]) * nu / path.speed(tau),
                                          nu + 0.25 * float(steps[k]) * (nud + nud_m), nud_m)
                    pddt, nddt = mid[2], mid[5]
                if tilt is not None:
                    # n_target = m / |m|, m = -e + c z, and its first two time derivatives
                    c, c1, _ = tilt(t)
                    c2 = tilt(t_ff)[2]
                    mm, m1, m2 = nt + c * z_up, ndt + c1 * z_up, nddt + c2 * z_up
                    r = math.sqrt(float(mm @ mm))
                    nt = mm / r
                    r1 = float(nt @ m1)
                    ndt = (m1 - nt * r1) / r
                    r2 = float(ndt @ m1 + nt @ m2)
                    nddt = (m2 - 2.0 * ndt * r1 - nt * r2) / r
                p, n, J, bias = m.kinematics(q, v)
                A, B = self._task_rows(J, n)
                pd, w_act = J[3:] @ v, J[:3] @ v
                ndot = _cross(w_act, n)
                a_lin = pddt + KD * (pdt - pd) + KP * (pt - p)
                b = nddt + KD * (ndt - ndot) + KP * (nt - n) - _cross(w_act, ndot)
                alpha = _cross(n, b)
                rhs = np.concatenate([a_lin - bias[3:], B @ (alpha - bias[:3])])
                AWAt = (A * W) @ A.T
                a = W * (A.T @ np.linalg.solve(AWAt, rhs))
                k_null = (KN if null_pull is None else KN * null_pull(t)) * (self.q_catch - q) - DN * v
                a += k_null - W * (A.T @ np.linalg.solve(AWAt, A @ k_null))
                Q[k], V[k], Acc[k], P[k], PT[k], Nn[k], NT[k] = q, v, a, p, pt, n, nt
                AP[k] = J[3:] @ a + bias[3:]
                last = k
                if k == n_steps:
                    break
                h = float(steps[k])
                # the path point and speed: RK4 of (17) in (nu_E, tau_E)
                k1 = (nud, nu / path.speed(tau))
                k2n, k2t = nu + 0.5 * h * k1[0], tau + 0.5 * h * k1[1]
                k2 = (nudot(t + 0.5 * h, k2t), k2n / path.speed(k2t))
                k3n, k3t = nu + 0.5 * h * k2[0], tau + 0.5 * h * k2[1]
                k3 = (nudot(t + 0.5 * h, k3t), k3n / path.speed(k3t))
                k4n, k4t = nu + h * k3[0], tau + h * k3[1]
                k4 = (nudot(t + h, k4t), k4n / path.speed(k4t))
                nu += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
                tau += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
                q_next = q + h * v + 0.5 * h * h * a     # constant acceleration over the step
                v_next = v + h * a
                if not (np.isfinite(q_next).all() and (np.abs(v_next) <= _DIVERGED * m.v_max).all()):
                    # the task feedback diverged (far beyond every joint limit): the rest of the
                    # phase holds the last state, and the row "P3 integration" marks the motion
                    # infeasible (the plant is never evaluated at non-finite states)
                    for j in range(k + 1, N1):
                        Q[j], V[j], Acc[j], P[j], PT[j], Nn[j], NT[j], AP[j] = Q[k], V[k], Acc[k], P[k], PT[k], Nn[k], NT[k], AP[k]
                    diverged = True
                    break
                q, v = q_next, v_next
        except np.linalg.LinAlgError:
            # a singular task Jacobian (a stretched arm): as a diverged integration
            diverged = True
            k0 = max(last, 0)
            if last < 0:
                Q[0], V[0], Acc[0] = q, v, np.zeros(NQ)
                P[0], Nn[0] = m.pose(q)
                PT[0], NT[0], AP[0] = P[0], Nn[0], np.zeros(3)
            for j in range(k0 + 1, N1):
                Q[j], V[j], Acc[j], P[j], PT[j], Nn[j], NT[j], AP[j] = Q[k0], V[k0], Acc[k0], P[k0], PT[k0], Nn[k0], NT[k0], AP[k0]
        return dict(t=times, q=Q, v=V, a=Acc, P=P, P_target=PT, n=Nn, n_target=NT, aP=AP,
                    diverged=diverged, tau_end=float(tau), nu_end=float(nu), nudot_end=float(nudot(float(times[-1]), tau)))

    @staticmethod
    def _task_rows(J, n):
        """The 5 x 7 task Jacobian [J_v (P); b_i^T J_w] (b_1, b_2 perpendicular to n) and B."""
        t = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        b1 = _unit(_cross(n, t))
        b2 = _cross(n, b1)
        B = np.vstack([b1, b2])
        return np.vstack([J[3:], B @ J[:3]]), B

    # -- P2, P4 ------------------------------------------------------------------------------
    def p2(self, m3: dict) -> tuple[float, NDArray[np.float64]]:
        """P2 for the P3 motion m3: (d, c), the arm held d seconds, then the quintic c of
        ``approach_motion`` to the P3 start state (q, qdot, qddot) at t_c. Cached in m3."""
        if "P2" not in m3:
            # the approach depends on the P3 start state only (not on t_f: a forward difference in
            # t_f reuses it); keyed by its exact bytes
            key = b"".join(m3[k][0].tobytes() for k in ("q", "v", "a"))
            if key not in self._approach:
                if len(self._approach) > 16:
                    self._approach.clear()
                self._approach[key] = approach_motion(self.start, m3["q"][0], m3["v"][0], m3["a"][0],
                                                      self.t_c - self.start.t, self.lim["v"], self.lim["a"],
                                                      self.s.min_approach)
            m3["P2"] = self._approach[key]
        out: tuple[float, NDArray[np.float64]] = m3["P2"]
        return out

    def p2_states(self, m3: dict, s: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """(q, qdot, qddot) of P2 at the times s (from its start), each (7, len(s))."""
        d, c = self.p2(m3)
        return approach_eval(self.start.q, d, c, s)

    def p4_profile(self, m3: dict, T4: float):
        """The braking of P4 along the path (module docstring, "P4"): (T_b, T_r, a_b, a(t)) with the
        path acceleration a(t) = nu_E' ramping linearly in T_r from the P3 end's gamma_O - gamma to
        a_b, held, and ramping to 0 in T_r at T_b = T4 - ``p4_settle``, a_b such that nu_E(T_b) = 0:
        a_b = -(nu_E(t_f) + a_0 T_r / 2) / (T_b - T_r)."""
        s = self.s
        T_b = max(float(T4) - s.p4_settle, 1e-3)
        T_r = min(s.p4_ramp, 0.5 * T_b)
        nu_s, a0 = m3["nu_end"], m3["nudot_end"]
        a_b = -(nu_s + 0.5 * a0 * T_r) / (T_b - T_r)

        def a(t: float, _tau: float = 0.0) -> float:
            if t <= T_r:
                return a0 + (a_b - a0) * t / T_r
            if t <= T_b - T_r:
                return a_b
            return a_b * max(T_b - t, 0.0) / T_r

        return T_b, T_r, a_b, a

    def p4_durations(self, m3: dict) -> list[float]:
        """The P4 durations of the structured search for the P3 motion m3: for each fraction f of
        ``p4_braking``, the T4 whose braking a_b is f times the largest the pressing bound allows
        with the normal along the path at the P3 end (gamma_O - gamma_min_p4 (1 + margin), at
        least 0.5 m/s^2), within ``T4_bounds``."""
        s = self.s
        a_max = max(self.path.gravity_along(m3["tau_end"]) - s.gamma_min_p4 * (1.0 + s.margin), 0.5)
        T_r = s.p4_ramp
        need = abs(m3["nu_end"] + 0.5 * m3["nudot_end"] * T_r)
        return [float(np.clip(T_r + need / (f * a_max) + s.p4_settle, *s.T4_bounds)) for f in s.p4_braking]

    def p4(self, m3: dict, T4: float) -> dict:
        """P4 (module docstring): the braking along the path from the P3 end state (``p4_profile``:
        the box point keeps to the ball's path, n.(a_P - g) = gamma_O - a(t) with the normal along
        the path; the normal turns towards n + ``p4_upright`` z by a quintic smoothstep; the null-
        space pull fades out over the ramp), ``p4_steps`` steps of the integration of P3, then the
        settle: the minimum-jerk quintic of ``p4_settle`` from the braked state to rest (the
        remaining redundant motion). Cached per T4 in m3 itself (its lifetime: an id-keyed entry
        could outlive m3 and be found again by a new motion at the same address)."""
        cache = m3.setdefault("p4_cache", {})
        key = float(T4)
        if key in cache:
            return cache[key]
        s = self.s
        T_b, T_r, _, a = self.p4_profile(m3, T4)
        c_up = s.p4_upright

        def tilt(t: float):
            u = min(max(t / T_b, 0.0), 1.0)
            return (c_up * u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u),
                    c_up * 30.0 * u * u * (1.0 - u) ** 2 / T_b,
                    c_up * 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T_b * T_b))

        def fade(t: float) -> float:
            u = min(t / T_r, 1.0)
            return 1.0 - u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u)

        # the steps: the knots of the returned cubic spline (its second derivative is linear between
        # knots): each ramp in ``p4_steps // 6`` steps, the hold in the rest, so that the corners of
        # the piecewise-linear a(t) are knots
        n_r = max(2, s.p4_steps // 6)
        n_m = max(1, s.p4_steps - 2 * n_r)
        steps = np.concatenate([np.full(n_r, T_r / n_r), np.full(n_m, (T_b - 2.0 * T_r) / n_m), np.full(n_r, T_r / n_r)])
        steps = steps[steps > 0.0]
        brake = self._track(m3["q"][-1], m3["v"][-1], m3["tau_end"], m3["nu_end"], steps, a, tilt=tilt, null_pull=fade,
                            gains=(self.KP4, self.KD4), midpoint=True)
        q, v, acc = brake["q"][-1], brake["v"][-1], brake["a"][-1]
        T_s = s.p4_settle
        q_rest = q + 0.5 * T_s * v + T_s * T_s / 12.0 * acc
        brake["T_b"] = T_b
        brake["settle"] = quintic_coefficients(q, v, acc, q_rest, np.zeros(NQ), np.zeros(NQ), T_s)
        cache[key] = brake
        return brake

    def phase_samples(self, c, T):
        s = np.linspace(0.0, T, self.s.phase_samples)
        q, v, a = quintic_eval(c, s)
        return s, q.T, v.T, a.T

    # -- constraints -------------------------------------------------------------------------
    def corners(self, nu0: float):
        k = self.s.sigmas
        hs = np.maximum(self.s.h0 + np.array([-1, -1, 0, 1, 1]) * k * self.sigma_s, 0.0)
        nus = nu0 + np.array([-1, 1, 0, -1, 1]) * k * self.sigma_v
        return hs, np.minimum(nus, 0.0)

    def constraints(self, z: NDArray[np.float64]) -> dict:
        """Named constraint rows g(z) <= 0, each divided by its scale (the last z's kept: the
        plan's final rows are those of the point the search accepted, not evaluated twice)."""
        key = tuple(float(x) for x in z)
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        self.evaluations += 1
        gamma, t_f, nu0, T4 = key
        m, lim, b = self.m, self.lim, self.s.box
        m3 = self.p3(gamma, t_f, nu0)
        if "P23" not in m3:     # P2 and P3 do not depend on T4: once per P3 motion
            q2, v2, a2 = (x.T for x in self.p2_states(m3, np.linspace(0.0, self.t_c - self.start.t, self.s.phase_samples)))
            Q23, V23, A23 = np.vstack([q2[1:], m3["q"]]), np.vstack([v2[1:], m3["v"]]), np.vstack([a2[1:], m3["a"]])
            m3["P23"] = (Q23, V23, A23, np.array([m.inverse_dynamics(q, v, a) for q, v, a in zip(Q23, V23, A23)]))
        Q23, V23, A23, tau23 = m3["P23"]
        m4 = self.p4(m3, T4)
        _, qs, vs, as_ = self.phase_samples(m4["settle"], self.s.p4_settle)
        q4, v4, a4 = np.vstack([m4["q"][1:], qs[1:]]), np.vstack([m4["v"][1:], vs[1:]]), np.vstack([m4["a"][1:], as_[1:]])
        Q, V, A = np.vstack([Q23, q4]), np.vstack([V23, v4]), np.vstack([A23, a4])
        tau = np.vstack([tau23, [m.inverse_dynamics(q, v, a) for q, v, a in zip(q4, v4, a4)]])
        gmin, gmax = gamma - self.s.delta_gamma, gamma + self.s.delta_gamma
        g3 = np.einsum("ij,ij->i", m3["n"], m3["aP"] - GRAVITY)
        g4 = np.concatenate([np.einsum("ij,ij->i", m4["n"][1:], m4["aP"][1:] - GRAVITY),
                             [m.normal_acceleration(q, v, a) for q, v, a in zip(qs[1:], vs[1:], as_[1:])]])
        # the joint limits of P2 and P4 densely (the quintics are cheap to sample; the torques,
        # which need the plant, at the phase samples above)
        if "P2 dense" not in m3:
            m3["P2 dense"] = self.p2_states(m3, np.linspace(0.0, self.t_c - self.start.t, 8 * self.s.phase_samples))
        q4d, v4d, a4d = quintic_eval(m4["settle"], np.linspace(0.0, self.s.p4_settle, 8 * self.s.phase_samples))
        q2d, v2d, a2d = m3["P2 dense"]
        Q = np.vstack([Q, q2d.T, q4d.T])
        V = np.vstack([V, v2d.T, v4d.T])
        A = np.vstack([A, a2d.T, a4d.T])
        hs, nus = self.corners(nu0)
        rho = b.rho
        z_max = np.asarray(zeno.zeno_time_max(hs, nus, rho, gmin, gmax))
        rebound = rho * rho * (nus ** 2 + 2 * gmax * hs) / (2 * gmin)
        top = b.wall_height - b.ball_radius
        # lateral offset of the free-flying ball from the box axis (the walls) until it lands: up to
        # the first P3 sample at which it has reached the bottom (its height over P along n <= 0;
        # after that the ball is in the box, no longer in free flight)
        pb = flight_state(self.path.x, self.path.t_ref, m3["t"])[:, :3]
        d = pb - m3["P"]
        height = np.einsum("ij,ij->i", d, m3["n"])
        landed = np.flatnonzero(height <= 0.0)
        k_land = int(landed[0]) + 1 if landed.size else height.size
        lateral = np.linalg.norm(d - height[:, None] * m3["n"], axis=1)[:k_land]
        cos_n = np.einsum("ij,ij->i", m3["n"], m3["n_target"])
        rows = {
            "joint position upper": ((Q - lim["q_hi"]) / np.pi).ravel(),
            "joint position lower": ((lim["q_lo"] - Q) / np.pi).ravel(),
            "joint speed": (np.abs(V) / lim["v"] - 1.0).ravel(),
            "joint acceleration": (np.abs(A) / lim["a"] - 1.0).ravel(),
            "torque": (np.abs(tau) / lim["tau"] - 1.0).ravel(),
            "P4 rest posture upper": (q4[-1] - lim["q_hi"]) / np.pi,
            "P4 rest posture lower": (lim["q_lo"] - q4[-1]) / np.pi,
            "path tracking": np.linalg.norm(m3["P"] - m3["P_target"], axis=1) / self.s.tracking_tolerance - 1.0,
            "box normal": (math.cos(math.radians(self.s.normal_tolerance_deg)) - cos_n) * 100.0,
            "relative acceleration lower": (gmin - g3) / self.s.delta_gamma if self.s.delta_gamma > 0 else gmin - g3,
            "relative acceleration upper": (g3 - gmax) / max(self.s.delta_gamma, 1.0),
            "P4 pressing": (self.s.gamma_min_p4 * (1 + self.s.margin) - g4) / self.s.gamma_min_p4,
            "zeno bound (29)": (z_max - t_f) / t_f,
            "walls (24)": rebound / top - 1.0,
            "walls lateral": lateral / b.play - 1.0,
            "P3 integration": np.array([1.0 if m3["diverged"] else -1.0]),
            "P4 integration": np.array([1.0 if m4["diverged"] else -1.0]),
        }
        self._last = (key, rows)
        return rows

    def vector(self, z) -> NDArray[np.float64]:
        return np.concatenate(list(self.constraints(z).values()))


#: Held durations of P2 tried by ``approach_motion`` (fractions of the longest).
_P2_DELAYS = 8


#: The shaping bumps of the approach (``approach_motion``) in the normalised time u in [0, 1]:
#: u^3 (1 - u)^3 and u^3 (1 - u)^3 (2 u - 1), each scaled to a largest value of 1; both vanish with
#: their first two derivatives at u = 0 and 1 (the end states are kept), the first moves the
#: speed towards the start or the end, the second flattens (or sharpens) the speed's bell.
def _bump(*roots: float) -> NDArray[np.float64]:
    c = np.zeros(8)
    p = np.polynomial.polynomial.polyfromroots(roots)
    c[:p.size] = p
    out: NDArray[np.float64] = c / np.max(np.abs(np.polynomial.polynomial.polyval(np.linspace(0.0, 1.0, 2001), c)))
    return out


_BUMPS = np.stack([_bump(0, 0, 0, 1, 1, 1), _bump(0, 0, 0, 1, 1, 1, 0.5)], axis=1)      # (8, 2)
#: Holds of ``approach_motion`` shaped (those whose quintic peaks least).
_SHAPED_DELAYS = 3
#: Grid of each bump's amplitude (fractions of the joint's travel scale) in the two refinement
#: stages of ``approach_motion``.
_SHAPE_GRID = np.linspace(-1.0, 1.0, 9)


def approach_motion(start: _Start, q1: NDArray[np.float64], v1: NDArray[np.float64], a1: NDArray[np.float64],
                    T: float, v_lim: NDArray[np.float64], a_lim: NDArray[np.float64],
                    min_T: float) -> tuple[float, NDArray[np.float64]]:
    """The approach P2 over T seconds from ``start`` to (q1, v1, a1): (d, c), the arm held d
    seconds, then the polynomial c (8 x 7, a septic in the time s from the hold's end) over
    T - d. From rest (a first plan, or a re-plan of a plan still at rest) d is chosen on a grid of
    ``_P2_DELAYS`` points in [0, T - min_T] to minimise the motion's largest joint speed or
    acceleration over its limit (``v_lim``, ``a_lim``): an end state moving fast from a nearby
    posture needs a short run-up (a long motion winds back first and peaks higher); from a
    moving state d = 0. The motion is the quintic through the two end states (position, speed,
    acceleration) plus, per joint, two shaping bumps (``_BUMPS``) that keep the end states: their
    amplitudes minimise that joint's largest speed or acceleration over its limit (a grid, then a
    finer grid around its best; per joint, as the limits are). Why: the quintic alone peaks at
    1.875 times the mean speed of a joint that travels far, and the P3 start state moves fast
    (the box at nu_E(0) along the path) and decelerates (gamma - gamma_O), so its speed peaks in
    P2, above the P3 start speed; the bumps flatten that peak towards the joint's mean speed where
    its acceleration allows (a septic of least peak, the amplitudes 0 being the quintic)."""
    # at rest: a first plan, or a plan held in its P2 (its spline's speed there is 0 to rounding)
    at_rest = bool(np.max(np.abs(start.v)) <= 1e-6 and np.max(np.abs(start.a)) <= 1e-4)
    delays = np.linspace(0.0, max(T - min_T, 0.0), _P2_DELAYS) if at_rest else np.zeros(1)
    u = np.linspace(0.0, 1.0, 32)
    k = np.arange(8)[:, None]
    # the bumps' speed and acceleration per unit amplitude in u: (2, 32)
    P1 = k * np.vstack([np.zeros_like(u), (u[None, :] ** k)[:-1]])
    P2 = k * (k - 1) * np.vstack([np.zeros((2, u.size)), (u[None, :] ** k)[:-2]])
    bv, ba = _BUMPS.T @ P1, _BUMPS.T @ P2
    Td = T - delays                                                          # (D,)
    # the quintic through the end states after each hold: speeds and accelerations (D, 7, 32)
    cq = np.stack([quintic_coefficients(start.q, start.v, start.a, q1, v1, a1, float(x)) for x in Td])   # (D, 6, 7)
    k6 = np.arange(6)
    su = u[None, :] * Td[:, None]                                                # (D, 32)
    pw = su[:, None, :] ** k6[None, :, None]                                     # (D, 6, 32)
    d1 = k6[None, :, None] * np.concatenate([np.zeros((Td.size, 1, u.size)), pw[:, :-1]], axis=1)
    d2 = (k6 * (k6 - 1))[None, :, None] * np.concatenate([np.zeros((Td.size, 2, u.size)), pw[:, :-2]], axis=1)
    qd = np.einsum("dkj,dku->dju", cq, d1)
    qdd = np.einsum("dkj,dku->dju", cq, d2)
    # the shaping for the holds whose quintic peaks least (``_SHAPED_DELAYS`` of them)
    keep = np.argsort(np.maximum(np.max(np.abs(qd), axis=2) / v_lim, np.max(np.abs(qdd), axis=2) / a_lim).max(axis=1),
                      kind="stable")[:_SHAPED_DELAYS]
    keep.sort()
    delays, Td, cq, qd, qdd = delays[keep], Td[keep], cq[keep], qd[keep], qdd[keep]
    scale = np.abs(q1 - start.q)[None, :] + (np.abs(start.v) + np.abs(v1))[None, :] * Td[:, None] + 1e-6   # (D, 7)
    grid = np.stack(np.meshgrid(_SHAPE_GRID, _SHAPE_GRID, indexing="ij"), axis=-1).reshape(-1, 2)      # (G, 2)
    center = np.zeros((Td.size, NQ, 2))
    width = scale
    peak_j = np.zeros((Td.size, NQ))
    for _stage in range(2):
        amps = center[:, :, None, :] + width[:, :, None, None] * grid[None, None]         # (D, 7, G, 2)
        v = qd[:, :, None, :] + (amps @ bv) / Td[:, None, None, None]
        a = qdd[:, :, None, :] + (amps @ ba) / (Td * Td)[:, None, None, None]
        peak = np.maximum(np.max(np.abs(v), axis=3) / v_lim[None, :, None], np.max(np.abs(a), axis=3) / a_lim[None, :, None])
        i = np.argmin(peak, axis=2)                                                      # (D, 7)
        center = np.take_along_axis(amps, i[:, :, None, None], axis=2)[:, :, 0, :]
        peak_j = np.take_along_axis(peak, i[:, :, None], axis=2)[:, :, 0]
        width = width / 4.0
    worst = np.max(peak_j, axis=1)
    n = int(np.argmin(worst))            # the first of equal peaks: the shortest hold
    # the septic: the quintic's coefficients plus the bumps' (in u) converted to s
    cs = np.vstack([cq[n], np.zeros((2, NQ))]) + (_BUMPS @ center[n].T) / (Td[n] ** np.arange(8))[:, None]
    return float(delays[n]), cs


def approach_eval(q0: NDArray[np.float64], d: float, c: NDArray[np.float64],
                  s: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(q, qdot, qddot), each (7, len(s)), of the approach ``approach_motion`` (q0 held for d
    seconds, then the polynomial c) at the times s from its start."""
    s = np.asarray(s, float)
    q, v, a = polynomial_eval(c, np.maximum(s - d, 0.0))
    held = s < d
    if np.any(held):
        q, v, a = q.copy(), v.copy(), a.copy()
        q[:, held] = np.asarray(q0, float)[:, None]
        v[:, held] = 0.0
        a[:, held] = 0.0
    return q, v, a


def _check_estimate(estimate: Estimate3D) -> None:
    if not isinstance(estimate, Estimate3D):
        raise ValueError(f"estimate must be an Estimate3D, got {type(estimate).__name__}")
    if not (math.isfinite(estimate.t_ref) and np.all(np.isfinite(estimate.x_ref))
            and np.all(np.isfinite(estimate.covariance))):
        raise ValueError("estimate has non-finite entries (t_ref, x_ref or covariance)")


def catch_uncertainty(estimate: Estimate3D, t: float) -> tuple[float, float, float]:
    """Standard deviations of the predicted ball at t: (largest of the position [m], along the path
    [m], of the speed along the path [m/s])."""
    P = propagate_covariance(estimate.covariance, t - estimate.t_ref)
    P = 0.5 * (P + P.T)
    v = flight_state(estimate.x_ref, estimate.t_ref, t)[3:]
    e = _unit(v)
    big = float(np.sqrt(max(np.linalg.eigvalsh(P[:3, :3]).max(), 0.0)))
    return big, float(np.sqrt(max(e @ P[:3, :3] @ e, 0.0))), float(np.sqrt(max(e @ P[3:, 3:] @ e, 0.0)))


def choose_catch(estimate: Estimate3D, start_time: float, q_start: ArrayLike, params: ArmPlannerParams,
                 model: ArmModel | None = None, v_start: ArrayLike | None = None,
                 a_start: ArrayLike | None = None) -> list[tuple[float, NDArray[np.float64]]]:
    """The reachable catch candidates on the predicted path, best first: (t_c, q_catch) with the
    box pose of the module docstring ("Catch point"); [] if none is reachable. A candidate passes
    when the box pose is within reach (IK) and two necessary conditions of a catch hold: the P3
    region (``p3_region``) is not empty for the box's speed capacity there
    (``ArmModel.speed_capacity`` less two ``margin``), and the approach from (q_start, v_start,
    a_start) to the P3 start state (q, qdot, qddot) of its best point (``_Problem.p3_start``: the
    box decelerating along the path at gamma - gamma_O, (17)), the P2 quintic, sampled, stays
    within the joint speeds and accelerations. Ordered by the smaller of the two margins
    (capacity over the region's best score, joint limit over the approach's peak), largest
    first."""
    model = model or arm_model(params.box)
    path = _Path(estimate.x_ref, estimate.t_ref)
    # the ball's fall below min_height bounds the candidates
    p0, v0 = path.at(start_time)
    g = -GRAVITY[2]
    disc = v0[2] ** 2 + 2 * g * (p0[2] - params.min_height)
    if disc < 0:
        return []
    t_low = start_time + (v0[2] + math.sqrt(disc)) / g
    t0 = start_time + params.min_approach
    if t_low <= t0:
        return []
    q_start = np.asarray(q_start, float)
    v_start = np.zeros(NQ) if v_start is None else np.asarray(v_start, float)
    a_start = np.zeros(NQ) if a_start is None else np.asarray(a_start, float)
    start = _Start(float(start_time), q_start, v_start, a_start)
    a_max = np.asarray(params.acceleration_limits, float)
    seeds = [q_start, np.asarray(params.rest, float)] + [np.asarray(q, float) for q in params.catch_seeds]
    cap = 1.0 - 2.0 * params.margin      # the capacity of the catch pose, less two margins (P3 moves off it)
    out = []
    last = None
    for t_c in np.linspace(t0, t_low, params.candidates):
        p_b, v = path.at(t_c)
        e = _unit(v)
        P = p_b + params.h0 * e
        if not model.within_reach(P, -e):
            continue
        ok = False
        for seed in ([last] if last is not None else []) + seeds:
            q, ok = model.inverse_kinematics(P, -e, seed)
            if ok:
                break
        if not ok:
            continue
        last = q
        # the P3 region for the box's speed capacity here (``p3_region``: walls, Zeno bound, box
        # speeds) and the approach (a minimum-jerk quintic peaks at 1.875 times its mean speed)
        _, sig_s, sig_v = catch_uncertainty(estimate, float(t_c))
        rows = p3_region(float(np.linalg.norm(v)), float(GRAVITY @ e), cap * model.speed_capacity(q, e), params,
                         sigma_s=sig_s, sigma_v=sig_v)
        if rows.size == 0:
            continue
        # the approach: the P2 quintic from the start state to the P3 start state of the best
        # region point (the box at nu_E(0) along the path, decelerating), its joint speeds and
        # accelerations sampled
        prob = _Problem(model, params, path, start, float(t_c), q, sig_s, sig_v)
        approach = 0.0
        for r in rows[:_APPROACH_ROWS]:
            try:
                v3, a3 = prob.p3_start(float(r[0]), float(r[2]))
            except np.linalg.LinAlgError:       # a singular task Jacobian at the catch posture
                break
            d, c2 = approach_motion(start, q, v3, a3, t_c - start_time, model.v_max, a_max, params.min_approach)
            qd = approach_eval(q_start, d, c2, np.linspace(0.0, t_c - start_time, 16))[1]
            approach = max(approach, float(1.0 / max(np.max(np.abs(qd).T / model.v_max), 1e-12)))
            if approach >= 1.0 / rows[0, 4]:
                break       # the ranking below saturates here
        if approach >= 1.0:
            out.append((-min(1.0 / rows[0, 4], approach), float(t_c), q))
    out.sort(key=lambda x: x[0])
    return [(t, q) for _, t, q in out]


# ---- the closed-form feasibility region of P3 (module docstring, "What the LWR can catch") -----
def p3_region(nu_O: float, gamma_O: float, capacity: float, params: ArmPlannerParams, *,
              sigma_s: float = 0.0, sigma_v: float = 0.0, n_gamma: int = 17, n_nu: int = 24) -> NDArray[np.float64]:
    """The analytic P3 candidates for a catch point where the ball moves at ``nu_O`` along its path,
    gravity's path component is ``gamma_O`` (15) and the box can run at ``capacity`` [m/s] along
    the path: rows (gamma, t_f, nu0, T4, score) on a (gamma, nu0) grid that meet, from the worst
    corner of the estimate's box (``sigma_s``, ``sigma_v`` along the path, ``params.sigmas``):

    * UZAS (20): rho^2 gamma_max < gamma_min;
    * the walls (24): rho^2 (nu0^2 + 2 gamma_max h0) / (2 gamma_min) <= wall_height - ball_radius;
    * the Zeno bound (29): t_f = max(t_f's lower bound, (1 + margin) Z_max) with Z_max of (27)-(28),
      within t_f's bounds;
    * the box speeds (17) along the path: nu_E(0) = nu_O + nu0 <= capacity and, with the constant
      path acceleration gamma_O - gamma, nu_E(t_f) = nu_E(0) - (gamma - gamma_O) t_f >= -capacity.

    ``score`` (smaller is better): the larger box speed of the two ends over the capacity, plus
    twice the reversed speed -nu_E(t_f) > 0 over it (P4 brakes a box running back up the path while
    it has to keep the ball pressed: harder). Sorted by score; T4 from the end speed
    (0.3 s + |nu_E(t_f)| [s/(m/s)], within its bounds). Empty when no grid point meets them: the
    catch point is outside the region."""
    s, b = params, params.box
    dg, rho, top = s.delta_gamma, b.rho, b.wall_height - b.ball_radius
    lo_t, hi_t = s.t_f_bounds
    g = np.linspace(*s.gamma_bounds, n_gamma)[:, None]
    nu0 = -np.linspace(0.0, nu_O, n_nu + 2)[None, 1:-1]
    G, N0 = np.broadcast_arrays(g, nu0)
    gmin, gmax = G - dg, G + dg
    k = s.sigmas
    ok = rho * rho * gmax < gmin
    rebound = np.zeros(G.shape)
    zmax = np.zeros(G.shape)
    for dh, dv in ((-1, -1), (-1, 1), (0, 0), (1, -1), (1, 1)):
        h = max(s.h0 + dh * k * sigma_s, 0.0)
        nu = np.minimum(N0 + dv * k * sigma_v, 0.0)
        rebound = np.maximum(rebound, rho * rho * (nu * nu + 2 * gmax * h) / (2 * np.where(ok, gmin, 1.0)))
        safe_min, safe_max = np.where(ok, gmin, 1.0), np.where(ok, gmax, 1.0)
        zmax = np.maximum(zmax, np.asarray(zeno.zeno_time_max(h, nu, rho, safe_min, safe_max)))
    t_f = np.maximum(lo_t, (1.0 + s.margin) * zmax)
    v0 = nu_O + N0
    v1 = v0 - (G - gamma_O) * t_f
    ok &= (rebound <= top) & (t_f <= hi_t) & (v0 <= capacity) & (v1 >= -capacity)
    score = np.maximum(np.abs(v0), np.abs(v1)) / capacity + 2.0 * np.maximum(-v1, 0.0) / capacity
    T4 = np.clip(0.3 + np.abs(v1), *s.T4_bounds)
    rows = np.column_stack([G[ok], t_f[ok], N0[ok], T4[ok], score[ok]])
    return rows[np.argsort(rows[:, 4], kind="stable")]


def least_capacity(nu_O: float, gamma_O: float, params: ArmPlannerParams) -> float:
    """The least box speed capacity [m/s] along the path for which ``p3_region`` is not empty (an
    exact estimate: bisection on the capacity, the grid of ``p3_region``); inf above 20 m/s."""
    lo, hi = 0.0, 20.0
    if p3_region(nu_O, gamma_O, hi, params).size == 0:
        return math.inf
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if p3_region(nu_O, gamma_O, mid, params).size:
            hi = mid
        else:
            lo = mid
    return hi


_MARGINED = ("joint", "torque", "P4")
#: The region points (best first) whose approach ``choose_catch`` tests: a candidate passes when
#: one of them fits the joint speeds.
_APPROACH_ROWS = 8
#: A P3 joint speed beyond this many times its limit is a diverged integration (``_Problem.p3``).
_DIVERGED = 20.0


def _initial_guess(prob: _Problem) -> NDArray[np.float64]:
    """A cold start for (42): on a grid of (gamma, nu0), t_f just above the Zeno bound (29), the
    walls (24) held; of those, the one whose box speed along the path (at the start of P3 and,
    with constant deceleration gamma - gamma_O, at its end) is smallest. The arm is not
    evaluated (analytic, cheap); without any such pair the middle of the bounds."""
    s, b = prob.s, prob.s.box
    lo_t, hi_t = s.t_f_bounds
    gamma_O = prob.path.gravity_along(prob.tau0)
    best, z0 = np.inf, None
    top = b.wall_height - b.ball_radius
    for gamma in np.linspace(*s.gamma_bounds, 9):
        gmin, gmax = gamma - s.delta_gamma, gamma + s.delta_gamma
        for nu0 in np.linspace(-prob.nu_O, 0.0, 21)[1:-1]:
            hs, nus = prob.corners(float(nu0))
            if np.max(b.rho ** 2 * (nus ** 2 + 2 * gmax * hs) / (2 * gmin)) > top:
                continue
            t_f = max(1.05 * float(np.max(zeno.zeno_time_max(hs, nus, b.rho, gmin, gmax))), lo_t)
            if t_f > hi_t:
                continue
            v0 = prob.nu_O + nu0
            v1 = v0 - (gamma - gamma_O) * t_f
            score = max(abs(v0), abs(v1)) + 3.0 * max(-v1, 0.0)   # braking presses only a box moving on
            if score < best:
                best, z0 = score, np.array([gamma, t_f, nu0, max(s.T4_bounds[0], min(0.3 + abs(v1), s.T4_bounds[1]))])
    if z0 is None:
        z0 = np.array([np.mean(s.gamma_bounds), np.mean(s.t_f_bounds), -0.5 * prob.nu_O, np.mean(s.T4_bounds)])
    return z0


def _plan_trajectory(prob: _Problem, z) -> tuple[PiecewisePolynomial, dict]:
    gamma, t_f, nu0, T4 = (float(x) for x in z)
    m3 = prob.p3(gamma, t_f, nu0)
    T2 = prob.t_c - prob.start.t
    n2 = max(4, int(math.ceil(T2 / prob.s.spline_step)))
    m4 = prob.p4(m3, T4)
    T_s = prob.s.p4_settle
    n4 = max(4, int(math.ceil(T_s / prob.s.spline_step)))
    q2 = prob.p2_states(m3, np.linspace(0.0, T2, n2 + 1))[0].T
    q4 = quintic_eval(m4["settle"], np.linspace(0.0, T_s, n4 + 1))[0].T
    t3 = m3["t"]
    breaks = np.concatenate([prob.start.t + np.linspace(0.0, T2, n2 + 1)[:-1], t3, t3[-1] + m4["t"][1:],
                             t3[-1] + m4["T_b"] + np.linspace(0.0, T_s, n4 + 1)[1:]])
    samples = np.vstack([q2[:-1], m3["q"], m4["q"][1:], q4[1:]]).T
    traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        breaks, samples, prob.start.v.reshape(-1, 1), np.zeros((NQ, 1)))
    phases = {"P2": (float(prob.start.t), float(prob.t_c)), "P3": (float(prob.t_c), float(t3[-1])),
              "P4": (float(t3[-1]), float(t3[-1] + m4["T_b"] + T_s))}
    return traj, phases


def check_plan(plan: ArmCatchPlan, params: ArmPlannerParams, *, samples_per_second: float = 2000.0,
               model: ArmModel | None = None) -> dict:
    """Dense re-evaluation of a plan's trajectory through the plant: the largest excess over each
    limit (positive = violated; joint limits in their units, the band and the pressing bound in
    m/s^2), at ``samples_per_second`` instants per second of each phase."""
    model = model or arm_model(params.box)
    traj = plan.trajectory
    if traj is None:
        raise ValueError("check_plan needs a plan with a trajectory")
    out: dict[str, float] = {}
    d1, d2 = traj.MakeDerivative(1), traj.MakeDerivative(2)
    names = list(plan.phase_times)
    times = [np.linspace(t0, t1, max(3, int((t1 - t0) * samples_per_second))) for t0, t1 in plan.phase_times.values()]
    t_all = np.concatenate(times)
    Q, V, A = (x.vector_values(t_all).T for x in (traj, d1, d2))
    # the torques and n . (a_P - g) of every sample in one vectorised pass (``ArmModel.dynamics``)
    TAU, G = model.dynamics(Q, V, A)
    ends = np.cumsum([0] + [t.size for t in times])

    def put(key, value):
        out[key] = max(out.get(key, -np.inf), float(np.max(value)))

    for name, i0, i1 in zip(names, ends[:-1], ends[1:]):
        q, v, a, tau, g = Q[i0:i1], V[i0:i1], A[i0:i1], TAU[i0:i1], G[i0:i1]
        put("joint position", np.maximum(q - model.q_upper, model.q_lower - q))
        put("joint speed", np.abs(v) - model.v_max)
        put("joint acceleration", np.abs(a) - np.asarray(params.acceleration_limits))
        put("torque", np.abs(tau) - model.tau_max)
        if name == "P3":
            put("relative acceleration band", np.maximum(plan.gamma_min - g, g - plan.gamma_max))
        elif name == "P4":
            put("P4 pressing", params.gamma_min_p4 - g)
    return out


def _worst(cons: dict, slack: float) -> float:
    """The largest scaled excess of the named constraint rows ``cons``, the rows of the margined
    limits (joints, torques, P4) less ``slack``."""
    return max(float(np.max(v)) - (slack if k.startswith(_MARGINED) else 0.0) for k, v in cons.items())


class _GradientBudget(Exception):
    """Raised in the repair's constraint function when ``ArmPlannerParams.repair_gradients`` is
    used up (Drake stops SNOPT at an exception in a callback and re-raises it)."""


#: The repair's rows kept one by one: those within this much (scaled) of their limit at the
#: repair's start point (``_RepairRows``).
_REPAIR_BAND = 0.25


class _RepairRows:
    """The rows of (42) that the repair hands to SNOPT: per named constraint, the rows within
    ``_REPAIR_BAND`` of their limit at the start point z0 one by one (those that can become active
    in the repair's few iterations), and the largest of the others as one row (so that the
    feasible set stays that of every row: max_i g_i <= 0 iff all g_i <= 0). Why: of the ~7300
    rows (the joint limits of P2 and the settle sampled densely) about 1 % lie within 0.1 of
    their limit, and the work outside the function evaluations grows with the row count
    (measured: 4 variables, 7300 rows, about 48 ms per gradient evaluation; 1000 rows 2.5 ms);
    with the rows far from their limit folded into one, SNOPT solves the same program (the
    inactive rows carry no multiplier) at a fraction of the cost."""

    def __init__(self, cons0: dict):
        self.keep = {k: np.flatnonzero(v > -_REPAIR_BAND) for k, v in cons0.items()}
        self.rest = {k: np.flatnonzero(v <= -_REPAIR_BAND) for k, v in cons0.items()}
        self.size = sum(i.size + (j.size > 0) for i, j in zip(self.keep.values(), self.rest.values()))

    def __call__(self, cons: dict) -> NDArray[np.float64]:
        parts = []
        for k, v in cons.items():
            parts.append(v[self.keep[k]])
            if self.rest[k].size:
                parts.append(np.max(v[self.rest[k]], keepdims=True))
        return np.concatenate(parts)


def _repair(*, prob: _Problem, z0: NDArray[np.float64], iterations: int, counts: list[int]) -> tuple:
    """(42) as a MathematicalProgram from ``z0`` (SNOPT, IPOPT as fallback, forward-difference
    gradients), at most ``iterations`` major iterations; (z, prob, solver, status, solved)."""
    s = prob.s
    lower, upper = prob.bounds()
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(4, "z")
    prog.AddBoundingBoxConstraint(lower, upper, z)
    dg, rho = s.delta_gamma, s.box.rho
    prog.AddCost(lambda x: -kappa_cost(x[0], dg, rho) * x[1], z)
    width = upper - lower
    # the proximity term (z - z0)^T W (z - z0) (Drake's quadratic error cost has no factor 1/2)
    w_prox = 2.0 * s.proximity / width ** 2
    if s.proximity > 0:
        prog.AddQuadraticErrorCost(np.diag(w_prox), z0, z)
    step = 1e-5 * width
    rows = _RepairRows(prob.constraints(z0))

    def objective(x):   # the program's cost, as SNOPT minimises it
        return float(-kappa_cost(x[0], dg, rho) * x[1] + np.sum(w_prox * (x - z0) ** 2))

    # the points SNOPT evaluated: the best within every row, else the least violating, kept for a
    # stop at the gradient budget (``ArmPlannerParams.repair_gradients``)
    seen: dict[str, Any] = {"feasible": None, "least": None}

    def note(x, values):
        worst = float(np.max(values))
        if worst <= 0.0 and (seen["feasible"] is None or objective(x) < seen["feasible"][0]):
            seen["feasible"] = (objective(x), x.copy())
        if seen["least"] is None or worst < seen["least"][0]:
            seen["least"] = (worst, x.copy())

    def g(x):
        if x.dtype == object:
            if counts[0] - gradients0 >= s.repair_gradients:
                raise _GradientBudget()
            counts[0] += 1
            xv = ExtractValue(x).ravel()
            base = rows(prob.constraints(xv))
            note(xv, base)
            J = np.empty((base.size, 4))
            for i in range(4):
                xp = xv.copy()
                h = step[i] if xv[i] + step[i] <= upper[i] else -step[i]
                xp[i] += h
                J[:, i] = (rows(prob.constraints(xp)) - base) / h
            return InitializeAutoDiff(base, J @ ExtractGradient(x))
        counts[1] += 1
        values = rows(prob.constraints(x))
        note(np.asarray(x, float), values)
        return values

    gradients0 = counts[0]
    n_rows = rows.size
    prog.AddConstraint(g, np.full(n_rows, -np.inf), np.zeros(n_rows), z)
    options: dict[str, dict[str, object]] = {
        "snopt": {"Major iterations limit": int(iterations), "Major feasibility tolerance": 1e-6,
                  "Major optimality tolerance": 1e-4, "Iterations limit": 20 * int(iterations)},
        "ipopt": {"max_iter": int(iterations)}}
    # one solver only (``s.solver``; the other if it is not available): a fallback after an
    # iteration limit would double the work the budget allows
    order = [s.solver] + [x for x in SOLVERS if x != s.solver]
    name = next((x for x in order if (SnoptSolver() if x == "snopt" else IpoptSolver()).available()), s.solver)
    try:
        result, used = solve_with_fallback(prog, z0, prefer=name, options=options, only=True)
    except RuntimeError as err:
        # the solver stopped by the gradient budget (the exception raised in ``g``): the best
        # evaluated point within every row is kept (as at the iteration limit), else it fails
        if counts[0] - gradients0 < s.repair_gradients or "_GradientBudget" not in str(err):
            raise
        budget = f"gradient budget of {s.repair_gradients} reached"
        if seen["feasible"] is not None:
            return np.clip(seen["feasible"][1], lower, upper), prob, name, f"repair: {budget} (feasible: kept)", True
        zl = seen["least"][1] if seen["least"] is not None else z0
        return np.clip(zl, lower, upper), prob, name, f"repair: {budget}", False
    zs = np.clip(result.GetSolution(z), lower, upper)
    status = status_text(str(result.get_solution_result()))
    # a point within every constraint at the iteration limit is a plan (feasible, the cost (42)
    # not fully minimised: in flight a feasible plan in time beats an optimal one late)
    counts[1] += 1
    solved = bool(result.is_success()) or (
        result.get_solution_result() == SolutionResult.kIterationLimit and float(np.max(prob.vector(zs))) <= 0.0)
    if solved and not result.is_success():
        status += " (feasible: kept)"
    return zs, prob, used, "repair: " + status, solved


def plan_arm_catch(estimate: Estimate3D, start: tuple, params: ArmPlannerParams | None = None, *,
                   warm: ArmCatchPlan | None = None, model: ArmModel | None = None) -> ArmCatchPlan:
    """Solve one catch plan (module docstring) from ``estimate`` (``Estimate3D``) for an arm whose
    plan starts at ``start`` = (t, q, qdot, qddot) (the switch time and the state there).
    ``warm``: the plan this one refines (its catch time and solution start the solve; a warm
    re-plan). Returns an ``ArmCatchPlan`` (failure ``"unreachable"`` or ``"planner"`` when it is
    not a plan)."""
    s = ArmPlannerParams() if params is None else params
    if not isinstance(s, ArmPlannerParams):
        raise ValueError(f"params must be an ArmPlannerParams, got {type(s).__name__}")
    _check_estimate(estimate)
    t_s = float(start[0])
    q_s, v_s, a_s = (np.asarray(x, float).reshape(NQ) for x in start[1:4])
    if not (math.isfinite(t_s) and np.all(np.isfinite(q_s)) and np.all(np.isfinite(v_s)) and np.all(np.isfinite(a_s))):
        raise ValueError("start = (t, q, qdot, qddot) has non-finite entries")
    model = model or arm_model(s.box)
    st = _Start(t_s, q_s, v_s, a_s)
    path = _Path(estimate.x_ref, estimate.t_ref)
    if warm is not None and warm.success and warm.t_catch - t_s >= s.min_approach:
        p_b, v = path.at(warm.t_catch)
        e = _unit(v)
        q_c, ok = model.inverse_kinematics(p_b + s.h0 * e, -e, warm.q_catch)
        candidates = [(warm.t_catch, q_c)] if ok else []
        if not ok:
            warm = None   # the kept catch point is out of reach: a cold choice of the catch point
    else:
        warm = None
    if warm is None:
        candidates = choose_catch(estimate, t_s, q_s, s, model, v_s, a_s)
    if not candidates:
        return ArmCatchPlan(success=False, failure=UNREACHABLE, estimate_time=estimate.t_ref,
                            status="no point of the predicted path within reach (inverse kinematics of the box "
                                   "pose with its normal along the path, joint limits) with a P3 region and an "
                                   "approach within the joint speeds")
    # the structured search (module docstring, "Solving"): per catch candidate (at most
    # ``catch_tries``), the warm start and the analytic points of ``p3_region``, best first, each
    # evaluated once through the plant (at most ``evaluations`` per candidate); the first within
    # every constraint is the plan
    evaluations = s.warm_evaluations if warm is not None else s.cold_evaluations
    # a warm re-plan may use half of the margin by which the program shrinks the joint, torque
    # and P4 limits (the reserve the cold plan leaves; the dense check holds the true limits)
    slack = 0.5 * s.margin / (1.0 - s.margin) if warm is not None else 0.0
    counts = [0, 0]
    best: tuple[float, Any, Any] | None = None       # (largest excess, z, problem) of the least violating
    found = None
    for t_c, q_c in candidates[:s.catch_tries]:
        _, sig_s, sig_v = catch_uncertainty(estimate, t_c)
        prob = _Problem(model, s, path, st, t_c, q_c, sig_s, sig_v)
        lower, upper = prob.bounds()
        trial = []
        if warm is not None:
            # the warm start, then with the box entering P3 slower by 5 and 10 % (the joint speeds
            # and accelerations fall with it: a warm start on a speed limit, as the solved (42)
            # leaves it, moves inside; the relative impact speed grows, the walls and Zeno rows
            # are evaluated)
            zw = np.array([warm.gamma, warm.t_f, warm.nu0, warm.T4])
            v_box = prob.nu_O + warm.nu0
            trial += [np.clip(zw + np.array([0.0, 0.0, -f * v_box, 0.0]), lower, upper) for f in (0.0, 0.05, 0.1)]
        _, v_c = path.at(t_c)
        e_c = _unit(v_c)
        rows = p3_region(prob.nu_O, float(GRAVITY @ e_c), (1.0 - 2.0 * s.margin) * model.speed_capacity(q_c, e_c), s,
                         sigma_s=sig_s, sigma_v=sig_v)
        # each P3 point with the P4 durations of its braking fractions ``p4_braking``
        # (``_Problem.p4_durations``; P2 and P3 evaluated once per point, as the trials come)
        trial += [r[:3] for r in rows]
        done = 0
        for z3 in trial:
            if done >= evaluations or found is not None:
                break
            if len(z3) == 4:
                zs_ = [z3]
            else:
                m3 = prob.p3(*(float(x) for x in np.clip(z3, lower[:3], upper[:3])))
                zs_ = [np.clip(np.array([*z3, T4]), lower, upper) for T4 in prob.p4_durations(m3)]
            for z in zs_:
                if done >= evaluations:
                    break
                done += 1
                counts[1] += 1
                worst = _worst(prob.constraints(z), slack)
                if best is None or worst < best[0]:
                    best = (worst, z, prob)
                if worst <= 0.0:
                    found = (z, prob)
                    break
        if found is not None:
            break
    iterations = s.warm_iterations if warm is not None else s.cold_iterations
    if found is not None:
        zs, prob = found
        used, solved = "search", True
        status = ("warm start feasible for the new estimate (kept)" if warm is not None and counts[1] == 1
                  else f"feasible point of the structured search ({counts[1]} evaluations)")
    elif best is not None and iterations > 0:
        # repair: SNOPT (IPOPT as fallback) from the least violating point, at most ``iterations``
        # major iterations of (42)
        zs, prob, used, status, solved = _repair(prob=best[2], z0=best[1], iterations=iterations, counts=counts)
    elif best is not None:
        zs, prob = best[1], best[2]
        used, solved, status = "search", False, f"no feasible point in {counts[1]} evaluations (no repair)"
    else:
        return ArmCatchPlan(success=False, failure=PLANNER, estimate_time=estimate.t_ref,
                            status="no candidate evaluated")
    t_c, q_c = prob.t_c, prob.q_catch
    dg, rho = s.delta_gamma, s.box.rho
    cons = prob.constraints(zs)
    # rows whose limits the program already shrinks by ``margin`` (the dense check below holds
    # the true limits) at 1e-3 of their scale, the others (path, normal, band, Zeno, walls) at 1e-5
    violated = [f"{k}: {np.max(v):.3g} (scaled excess)" for k, v in cons.items()
                if np.max(v) > (1e-3 + slack if k.startswith(_MARGINED) else 1e-5)]
    gamma, t_f, nu0, T4 = (float(x) for x in zs)
    gmin, gmax = gamma - dg, gamma + dg
    hs, nus = prob.corners(nu0)
    common: dict[str, Any] = dict(solver=used, status=status, t_catch=float(t_c), gamma=gamma, gamma_min=gmin, gamma_max=gmax,
                  t_f=t_f, nu0=nu0, h0=s.h0, T4=T4, q_catch=q_c,
                  zeno_time_max=float(np.max(zeno.zeno_time_max(hs, nus, rho, gmin, gmax))),
                  objective=float(kappa_cost(gamma, dg, rho) * t_f), gradient_evaluations=counts[0],
                  value_evaluations=counts[1], estimate_time=float(estimate.t_ref))
    m3 = prob.p3(gamma, t_f, nu0)
    p_catch = m3["P_target"][0]
    if not np.all(np.isfinite(zs)):
        return ArmCatchPlan(success=False, failure=PLANNER, violated_constraints=("non-finite solution",),
                            p_catch=p_catch, **common)
    if not solved or violated:
        # not a plan: no trajectory, no dense check (a failed in-flight attempt costs no more)
        return ArmCatchPlan(success=False, failure=PLANNER, violated_constraints=tuple(violated), p_catch=p_catch,
                            **common)
    traj, phases = _plan_trajectory(prob, zs)
    plan = ArmCatchPlan(success=False, failure=PLANNER, violated_constraints=tuple(violated), p_catch=p_catch,
                        trajectory=traj, phase_times=phases, **common)
    dense = check_plan(plan, s, model=model, samples_per_second=s.check_rate)
    violated += [f"{k} (dense check): {v:.3g} beyond the limit" for k, v in dense.items() if v > 1e-6]
    ok = solved and not violated
    if not ok:
        return replace(plan, trajectory=None, violated_constraints=tuple(violated))
    return replace(plan, success=True, failure=None)


#: Modelled duration of an arm plan's solve from its work (``SolveTimeModel``): per gradient
#: evaluation of the repair (five evaluations of the motion and constraints: the forward
#: differences, and SNOPT's own work), per value-only evaluation (the structured search's, the
#: warm start's) and, as the overhead, the catch-point IK and the dense check of the plan. From
#: the thread CPU times of ``benchmarks/arm_catch_planner.py --repeats 5 --cold-spread 30`` on the
#: quiet machine (load 0.9-1.2, least of the repeats): a kept warm start (one evaluation) 14.6 ms
#: (the median of eight), one full evaluation of the motion and constraints 8.0 ms (a new P3
#: motion; least of 7 passes over 15 points), the repairs of the spread 32-39 ms per gradient
#: (seeds 0, 4, 12: 14, 13, 10 gradients; 0.52, 0.50, 0.34 s in all, this model 9-24 % above).
#: The cold choice of the catch point (its IK over the candidate times, about 25 ms) is not in
#: it: the nominal cold plan of one evaluation measures 38 ms, this model 15 ms. Before the
#: vectorised dense check and the repair's row folding the same runs measured 39.8 ms, 61 ms per
#: gradient and 95 ms (the constants were 31 ms + 60 ms per gradient + 7 ms per value). (The
#: script's least-squares fit, 22 ms + 32 ms per gradient + 3.1 ms per value here, is
#: ill-conditioned: in these solves the two counts rise together.) In flight only the cold
#: budget's side moves: a cold re-plan with one gradient and up to 13 values now fits in 0.15 s.
ARM_SOLVE_TIME_MODEL = SolveTimeModel(overhead=0.007, per_gradient=0.035, per_value=0.008)
#: The two latency modes of ``ArmCatchPlanner`` (as ``OnlineCatchPlanner``'s).
LATENCIES = ("modelled", "measured")


class ArmCatchPlanner(LeafSystem):
    """The arm's desired joint motion from in-flight catch plans (module docstring).

    .. pydrake_system::

        name: ArmCatchPlanner
        input_ports:
        - estimate
        - arm_state
        output_ports:
        - q_desired
        - v_desired
        - a_desired
        - plan

    ``nominal``: a plan made before the throw for the expected flight (the offline plan; the 2-D
    online loop starts on one too), in force from the start; without it the first plan is made
    in flight (a cold plan). ``replan`` False follows the nominal plan throughout.

    Inputs: ``estimate`` (44, ``ballistic3d.pack_estimate``: t_ref, x_ref, covariance, valid) and
    ``arm_state`` (14: q, v of the LWR). Outputs ``q_desired``, ``v_desired``, ``a_desired`` (7
    each): the plan in force at the last ``period`` update (the rest posture before the first
    plan); ``plan``: the ``ArmCatchPlan`` in force (None before the first). All outputs depend on
    state only.

    Schedule. Every ``replan_period`` (a periodic unrestricted update) the planner reads the
    estimate; an invalid one, one with a non-finite entry (NaN never reaches the solver) or one
    whose predicted catch point is uncertain by more than ``max_position_sigma`` (one standard
    deviation, largest axis) is skipped and the current plan stays. Otherwise it plans from the
    switch time t_s = t + budget (``cold_budget`` for the first plan, ``warm_budget`` for a
    re-plan): the first plan from the measured arm state (held over the budget), a re-plan from
    the active plan's state at t_s, warm-started from it (``plan_arm_catch(..., warm=...)``).
    The solve's duration is modelled (``latency="modelled"``, ``solve_time_model`` of its work:
    the result is the same on any machine) or measured (wall clock); a plan whose solve outlasts
    its budget is refused (its switch would come after the motion it starts from), so is a failed
    plan; the active plan stays. Re-plans stop once t_s would come later than ``min_lead`` before
    the catch (or ``params.min_approach``, the least P2 a re-plan needs, if larger). Every attempt
    is logged (``plans(context)``).
    """

    def __init__(self, params: ArmPlannerParams | None = None, *, nominal: ArmCatchPlan | None = None,
                 replan: bool = True, period: float = 1e-3,
                 replan_period: float = 0.025, cold_budget: float = 0.15, warm_budget: float = 0.1,
                 min_lead: float = 0.05, latency: str = "modelled",
                 solve_time_model: SolveTimeModel = ARM_SOLVE_TIME_MODEL):
        super().__init__()
        s = ArmPlannerParams() if params is None else params
        if not isinstance(s, ArmPlannerParams):
            raise ValueError(f"params must be an ArmPlannerParams, got {type(s).__name__}")
        self.params, self.replan = s, bool(replan)
        self.period = require_range("period", period, 0.0, None, lo_open=True)
        self.replan_period = require_range("replan_period", replan_period, 0.0, None, lo_open=True)
        self.cold_budget = require_range("cold_budget", cold_budget, 0.0, None, lo_open=True)
        self.warm_budget = require_range("warm_budget", warm_budget, 0.0, None, lo_open=True)
        self.min_lead = require_range("min_lead", min_lead, 0.0, None)
        if latency not in LATENCIES:
            raise ValueError(f"latency = {latency!r} is not one of {LATENCIES}")
        if not isinstance(solve_time_model, SolveTimeModel):
            raise ValueError(f"solve_time_model must be a SolveTimeModel, got {type(solve_time_model).__name__}")
        self.latency, self.solve_time_model = latency, solve_time_model
        self._est = self.DeclareVectorInputPort("estimate", ESTIMATE3D_SIZE)
        self._arm = self.DeclareVectorInputPort("arm_state", 2 * NQ)
        if nominal is not None and not (isinstance(nominal, ArmCatchPlan) and nominal.success):
            raise ValueError("nominal must be a successful ArmCatchPlan (plan_arm_catch for the expected throw)")
        self._st = self.DeclareAbstractState(AbstractValue.Make(dict(active=nominal, pending=None, plans=())))
        out0 = np.concatenate([np.asarray(s.rest, float), np.zeros(2 * NQ)]) if nominal is None else np.concatenate(
            nominal.state(nominal.t_start))
        self._out = self.DeclareDiscreteState(out0)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.replan_period, 0.0, self._update_plan)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update_output)
        xd = {self.xd_ticket()}
        for i, name in enumerate(("q_desired", "v_desired", "a_desired")):
            self.DeclareVectorOutputPort(name, NQ, functools.partial(self._calc_out, i), prerequisites_of_calc=xd)
        self.DeclareAbstractOutputPort("plan", lambda: AbstractValue.Make(None), self._calc_plan,
                                       prerequisites_of_calc={self.abstract_state_ticket(self._st)})

    # ---- queries -------------------------------------------------------------------------
    def plans(self, context: Context) -> tuple:
        """Every plan attempt: dicts with ``time``, ``switch_time``, ``solve_time`` (the one used),
        ``modelled_solve_time``, ``measured_solve_time`` (wall clock, metadata), ``warm``,
        ``accepted``, ``reason`` and ``plan`` (the ``ArmCatchPlan``)."""
        return context.get_abstract_state(int(self._st)).get_value()["plans"]

    @staticmethod
    def _in_force(st: dict, t: float) -> ArmCatchPlan | None:
        if st["pending"] is not None and t >= st["pending"][0] - 1e-9:
            return st["pending"][1]
        return st["active"]

    def _calc_out(self, i, context, output):
        output.SetFromVector(context.get_discrete_state(self._out).value()[i * NQ:(i + 1) * NQ])

    def _calc_plan(self, context, output):
        st = context.get_abstract_state(int(self._st)).get_value()
        output.set_value(self._in_force(st, context.get_time()))

    def _update_output(self, context, discrete_state):
        t = context.get_time()
        plan = self._in_force(context.get_abstract_state(int(self._st)).get_value(), t)
        if plan is None:
            return
        q, v, a = plan.state(t)
        discrete_state.get_mutable_vector(int(self._out)).SetFromVector(np.concatenate([q, v, a]))

    def _update_plan(self, context, state):
        t = context.get_time()
        old = context.get_abstract_state(int(self._st)).get_value()
        st = dict(old)
        if st["pending"] is not None and t >= st["pending"][0] - 1e-9:
            st["active"], st["pending"] = st["pending"][1], None
        if self.replan or st["active"] is None:
            if st["pending"] is None:
                st = self._attempt(context, t, st)
        if any(st[k] is not old[k] for k in st):
            state.get_mutable_abstract_state(int(self._st)).set_value(st)

    def _attempt(self, context, t: float, st: dict) -> dict:
        vec = np.asarray(self._est.Eval(context), float)
        if vec[-1] < 0.5 or not np.all(np.isfinite(vec)):
            return st
        est = unpack_estimate(vec)
        active = st["active"]
        warm = active is not None and active.success
        t_s = t + (self.warm_budget if warm else self.cold_budget)
        if warm and t_s > active.t_catch - max(self.min_lead, self.params.min_approach):
            # (a re-plan needs ``min_approach`` of P2 before the kept catch time)
            return st
        # the uncertainty of the predicted catch point (the active plan's, else 0.3 s ahead)
        t_pred = active.t_catch if warm else t_s + 0.3
        if catch_uncertainty(est, t_pred)[0] > self.params.max_position_sigma:
            return st
        if warm:
            q0, v0, a0 = active.state(t_s)
        else:
            arm = np.asarray(self._arm.Eval(context), float)
            if not np.all(np.isfinite(arm)):
                return st
            q0, v0, a0 = arm[:NQ], np.zeros(NQ), np.zeros(NQ)
        wall = time.perf_counter()
        plan = plan_arm_catch(est, (t_s, q0, v0, a0), self.params, warm=active if warm else None)
        wall = time.perf_counter() - wall
        modelled = self.solve_time_model.seconds(plan.gradient_evaluations, plan.value_evaluations)
        solve = modelled if self.latency == "modelled" else wall
        budget = t_s - t
        accepted = plan.success and solve <= budget
        reason = None if accepted else (f"{plan.failure}: {plan.status}; " + "; ".join(plan.violated_constraints)
                                        if not plan.success else f"late: solve {solve:.3f} s > budget {budget:.3f} s")
        if reason:
            _log.debug("arm plan at t = %.3f refused: %s", t, reason)
        entry = dict(time=float(t), switch_time=float(t_s), solve_time=float(solve), modelled_solve_time=float(modelled),
                     measured_solve_time=float(wall), warm=bool(warm), accepted=bool(accepted), reason=reason, plan=plan)
        st = dict(st, plans=st["plans"] + (entry,))
        if accepted:
            st["pending"] = (t_s, plan)
        elif plan.failure == UNREACHABLE and active is not None and t < active.t_start:
            # the throw cannot be caught anywhere within reach: the plan in force (the nominal
            # one), not yet moving the arm, is dropped (the arm stays at rest, nothing attempted
            # blindly)
            st["active"] = None
        return st
