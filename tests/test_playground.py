"""The live playground (``diagrams.playground``, ``python -m diagrams play NAME``) run headless:
sliders are set through Meshcat's API (``SetSliderValue``), buttons are pressed through the
websocket message a browser sends (``_InjectWebsocketMessage``, Drake's own test hook), and the
simulated systems must respond. One test drives the Meshcat page in a real (headless) Chromium
as a person would: it drags a slider with the mouse.

Meshcat serves on localhost; the suite's ``DRAKE_ALLOW_NETWORK=none`` turns it off, so these
tests allow exactly that ("meshcat": no package downloads)."""
from __future__ import annotations

import base64
import math
import os
import re
import shutil
import time

import msgpack
import numpy as np
import pytest

from diagrams import playground as P

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def meshcat():
    saved = os.environ.get("DRAKE_ALLOW_NETWORK")
    os.environ["DRAKE_ALLOW_NETWORK"] = "meshcat"
    try:
        from pydrake.geometry import Meshcat

        m = Meshcat()
    finally:
        if saved is None:
            os.environ.pop("DRAKE_ALLOW_NETWORK", None)
        else:
            os.environ["DRAKE_ALLOW_NETWORK"] = saved
    yield m


def press(meshcat, name: str) -> None:
    """A click on the button ``name``, as the browser reports it over the websocket."""
    meshcat._InjectWebsocketMessage(msgpack.packb({"type": "button", "name": name}))


# ---- dribble-1dof ----------------------------------------------------------------------------

def _orbit_apex(setting: P.DribbleSetting, scenario) -> float:
    from systems.dribbling.cycle import limit_cycle

    orbit = limit_cycle(setting.ball(scenario.ball), setting.hand(scenario.hand))
    return float(np.max(orbit["z_ball"]))


def test_amplitude_slider_changes_hand_and_ball_apex(meshcat):
    """A moved to 0.25 m: from the next hand cycle on the hand's apex is z0 + 0.25 and the ball
    settles on the exact orbit of the new setting (|lambda| = 0.85: 0.85^15 = 9 % of the start
    error left after 15 cycles), far from the old orbit's apex; the read-out shows |lambda|."""
    pg = P.Dribble1DofPlayground(meshcat, realtime_rate=0.0)
    s = pg.scenario
    try:
        pg.advance_to(2.6)
        assert meshcat.GetSliderValue(pg.LAMBDA) == pytest.approx(pg.stability(wait=True), abs=1e-3)
        before = pg.cycles[-1]
        assert before["hand_apex"] == pytest.approx(s.hand.z0 + 0.17, abs=1e-3) and before["contact"]
        meshcat.SetSliderValue("A [m]", 0.25)
        t_set = pg.time
        pg.advance_to(t_set + 16 * 0.52)
        after = [c for c in pg.cycles if c["t"] > t_set]
        assert after[0]["setting"].A == 0.25 and all(c["setting"].A == 0.25 for c in after)
        assert all(c["hand_apex"] == pytest.approx(s.hand.z0 + 0.25, abs=1e-3) for c in after)
        assert all(c["contact"] for c in after)
        new_apex, old_apex = _orbit_apex(pg.setting, s), _orbit_apex(before["setting"], s)
        assert abs(new_apex - old_apex) > 0.05
        assert after[-1]["ball_apex"] == pytest.approx(new_apex, abs=0.01)
        lam = pg.stability(wait=True)
        pg.step()
        assert meshcat.GetSliderValue(pg.LAMBDA) == pytest.approx(lam, abs=1e-3)
    finally:
        pg.close()


def test_stiffness_and_cor_sliders_reach_the_diagram_and_the_read_out(meshcat):
    """K_H and COR take effect at the next cycle boundary: the diagram in use is built with them
    (its ball's contact force is -K_H d) and |lambda| on the read-out is the exact route's for
    the slider setting (complex multipliers of a map with determinant COR^2: |lambda| = COR);
    a setting without a dribbling orbit reads -1."""
    from systems.dribbling.cycle import poincare_eigenvalues

    pg = P.Dribble1DofPlayground(meshcat, realtime_rate=0.0)
    try:
        pg.advance_to(0.3)
        meshcat.SetSliderValue("floor COR", 0.7)            # the Fig. 11 hand cannot keep that ball
        pg.step()
        assert math.isnan(pg.stability(wait=True))
        pg.step()
        assert meshcat.GetSliderValue(pg.LAMBDA) == -1.0
        meshcat.SetSliderValue("K_H [N/m]", 500.0)
        meshcat.SetSliderValue("floor COR", 0.9)
        pg.step()
        lam = pg.stability(wait=True)
        assert lam == pytest.approx(0.9, abs=1e-6)
        ref = poincare_eigenvalues(pg.requested.ball(pg.scenario.ball), pg.requested.hand(pg.scenario.hand))
        assert lam == pytest.approx(ref.spectral_radius, rel=1e-9)
        pg.step()
        assert meshcat.GetSliderValue(pg.LAMBDA) == pytest.approx(0.9, abs=1e-3)
        assert pg.ball_params.K_H == 200.0           # not yet: the cycle that started at 0 s runs on
        pg.advance_to(1.2)
        assert (pg.ball_params.K_H, pg.ball_params.COR) == (500.0, 0.9)
        assert pg.cycles[0]["setting"] == P.DribbleSetting(200.0, 0.17, 0.52, 0.85)
        assert pg.cycles[-1]["setting"] == pg.setting == P.DribbleSetting(500.0, 0.17, 0.52, 0.9)
        ball = pg.parts["ball"]
        for _ in range(400):                          # until the ball is in hand contact
            pg.step()
            ctx = ball.GetMyContextFromRoot(pg.simulator.get_context())
            if ball.GetOutputPort("phase").Eval(ctx)[0] == 1:
                break
        z = ball.ball_state(ctx)[0]
        d = z + pg.ball_params.r_B - _hand_z(pg)
        assert d > 0 and ball.GetOutputPort("contact_force").Eval(ctx)[0] == pytest.approx(-500.0 * d, rel=1e-9)
    finally:
        pg.close()


def _hand_z(pg) -> float:
    """The hand's height at the instant the exact ball holds (its ``t_state``)."""
    ball = pg.parts["ball"]
    events = ball.GetMyContextFromRoot(pg.simulator.get_context()).get_discrete_state(ball.GROUP_EVENTS)
    return float(ball.flow.hand_z(events.CopyToVector()[ball.DISCRETE_T_STATE]))


def test_reinitialising_with_the_same_setting_keeps_the_motion(meshcat):
    """The hand-over between cycles (new diagram, the ball's and the observer's discrete state
    copied at the same time) leaves the motion as the uninterrupted Fig. 20 run has it: the
    ball, the observer's estimate 50 ms after each hand-over and at the end, the floor-impact count."""
    from diagrams.dribbling.one_dof import simulate_dribbling_1dof

    pg = P.Dribble1DofPlayground(meshcat, realtime_rate=0.0)
    samples = []

    def sample():
        ctx = pg.simulator.get_context()
        ball, obs = pg.parts["ball"], pg.parts["observer"]
        x = ball.ball_state(ball.GetMyContextFromRoot(ctx))
        x_hat = obs.GetOutputPort("ball_state_estimate").Eval(obs.GetMyContextFromRoot(ctx))
        samples.append((ctx.get_time(), *x, *x_hat))

    try:
        for k in range(1, 5):                       # hand over at four cycle boundaries
            pg.advance_to(0.52 * k)
            pg.reinitialise(pg.setting)
            pg.advance_to(0.52 * k + 0.05)
            sample()
        pg.advance_to(3.0)
        sample()
        ball = pg.parts["ball"]
        _, n_impacts, _ = ball.floor_events(ball.GetMyContextFromRoot(pg.simulator.get_context()))
    finally:
        pg.close()
    ref = simulate_dribbling_1dof(**dict(pg.scenario.simulate_kwargs(), duration=3.0))
    assert n_impacts == ref.n_floor_impacts >= 4
    for t, *values in samples:
        i = int(np.argmin(np.abs(ref.t - t)))
        assert abs(ref.t[i] - t) < 1e-9
        np.testing.assert_allclose(values, [ref.z_ball[i], ref.zdot_ball[i], ref.z_hat[i], ref.zdot_hat[i]],
                                   atol=1e-9, err_msg=f"t = {t}")


def test_new_ball_button_and_stop_button(meshcat):
    """"New ball" throws the scenario's ball up at once; "Stop" ends a run before its duration."""
    pg = P.Dribble1DofPlayground(meshcat, realtime_rate=0.0)
    try:
        pg.advance_to(1.0)
        press(meshcat, pg.NEW_BALL)
        pg.step()
        ball = pg.parts["ball"]
        z, v = ball.ball_state(ball.GetMyContextFromRoot(pg.simulator.get_context()))
        z0, v0 = pg.scenario.ball_initial_state
        assert abs(z - z0) < 0.06 and abs(v - v0) < 0.2      # one 1/60 s frame of flight from (z0, v0)
        press(meshcat, P.STOP_BUTTON)
        r = P.run_playground(pg, duration=30.0)
        assert r.ended_by == "stop button" and r.simulated < 1.1
    finally:
        pg.close()


# ---- dribble-elastic-arm ---------------------------------------------------------------------

def test_elastic_arm_stiffness_follows_sigma_and_setpoint_reaches_the_controller(meshcat):
    """sigma 0 -> 10 deg on the slider: the springs' setting follows through the adjusters' lag,
    sigma(t) = 10 (1 - exp(-(t - t_set) / VSA_LAG)), and K_eff rises with it; the set-point
    sliders reach the dribbling controller's input."""
    from diagrams.dribbling.elastic_arm import VSA_LAG

    pg = P.ElasticArmPlayground(meshcat, realtime_rate=0.0, horizon=1.0)
    try:
        pg.advance_to(0.1)
        assert pg.sigma_in_effect() == pytest.approx(0.0, abs=1e-12)
        K0 = pg.K_eff()
        meshcat.SetSliderValue(pg.SIGMA, 10.0)
        meshcat.SetSliderValue(pg.PHI, 5.0)
        t_set = pg.time
        pg.advance_to(0.4)
        expected = 10.0 * (1.0 - math.exp(-(pg.time - t_set) / VSA_LAG))
        assert pg.sigma_in_effect() == pytest.approx(expected, abs=1e-3)
        K1 = pg.K_eff()
        assert K1 > 1.5 * K0
        ctrl = pg.built.diagram.GetSubsystemByName("dribbling_controller")
        sp = ctrl.GetInputPort("setpoint").Eval(ctrl.GetMyContextFromRoot(pg.simulator.get_context()))
        np.testing.assert_allclose(sp, [math.radians(5.0), 0.4], atol=1e-12)
        assert pg.failure is None
        pg.step()
        while pg._frames % 6:                          # the read-outs are refreshed every 6th frame
            pg.step()
        assert meshcat.GetSliderValue(pg.SIGMA_SHOWN) == pytest.approx(pg.history[-1][2], abs=0.006)
    finally:
        pg.close()


# ---- catch -------------------------------------------------------------------------------------

def test_catch_throws_on_the_button_with_the_sliders_speed_angle_and_noise(meshcat):
    """No throw until "Throw" is pressed; then a trial with the camera noise of the slider, and
    10 ms after the release the ball flies at the sliders' speed and angle."""
    pg = P.CatchPlayground(meshcat, realtime_rate=0.0, first_throw=False)
    try:
        pg.advance_to(0.5)
        assert pg.trial is None and pg.throws == []
        speed, angle = round(pg.nominal_speed + 0.2, 2), round(pg.nominal_angle - 2.0, 1)
        meshcat.SetSliderValue(pg.SPEED, speed)
        meshcat.SetSliderValue(pg.ANGLE, angle)
        meshcat.SetSliderValue(pg.NOISE, 5.0)
        press(meshcat, pg.THROW)
        pg.step()
        trial = pg.trial
        assert trial is not None and trial.camera.sigma == pytest.approx(0.005)
        pg.advance_to(pg._start + trial.throw_time)
        h = trial.handles
        ctx = h.plant.GetMyContextFromRoot(trial.simulator.get_context())
        v = h.plant.EvalBodySpatialVelocityInWorld(ctx, h.ball).translational()
        np.testing.assert_allclose(v[[0, 2]], speed * np.array([math.cos(math.radians(angle)),
                                                                 math.sin(math.radians(angle))]), rtol=1e-12)
        p0 = h.plant.EvalBodyPoseInWorld(ctx, h.ball).translation()
        pg.advance_to(pg.time + 0.1)                # in flight: the ballistic path from there
        p1 = h.plant.EvalBodyPoseInWorld(ctx, h.ball).translation()
        dt = trial.simulator.get_context().get_time() - trial.throw_time
        np.testing.assert_allclose(p1[[0, 2]], p0[[0, 2]] + dt * v[[0, 2]] + [0.0, -0.5 * 9.81 * dt * dt], atol=2e-3)
        assert pg.throws == []
    finally:
        pg.close()


# ---- the CLI, recording, bad input --------------------------------------------------------------

def _animation(html: str) -> dict:
    """path -> number of position keyframes of the recorded animation in a StaticHtml page."""
    for blob in re.findall(r"base64,([A-Za-z0-9+/=]+)\"", html):
        data = base64.b64decode(blob)
        if b"set_animation" in data[:40]:
            unpacker = msgpack.Unpacker(raw=True, strict_map_key=False)
            unpacker.feed(data)
            msg = next(unpacker)
            return {a[b"path"].decode(): {t[b"name"].decode(): [k[b"value"] for k in t[b"keys"]]
                                          for t in a[b"clip"][b"tracks"]} for a in msg[b"animations"]}
    return {}


def test_cli_play_at_real_time_with_a_recording(tmp_path, monkeypatch, capsys):
    """``python -m diagrams play dribble-1dof --duration 1.5 --record FILE``: paced at real time
    (the simulator's target rate 1: at least 1.5 s of wall time), ended by the duration, a
    self-contained replay whose animation holds the bouncing ball frame by frame."""
    from diagrams.cli import main

    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "meshcat")
    out = tmp_path / "replay.html"
    t0 = time.perf_counter()
    assert main(["play", "dribble-1dof", "--duration", "1.5", "--record", str(out)]) == 0
    wall = time.perf_counter() - t0
    text = capsys.readouterr().out
    assert "ended by duration at 1.50 s" in text and "x real time" in text and str(out) in text
    assert wall >= 1.5
    html = out.read_text()
    assert re.findall(r"<script[^>]*\ssrc=", html) == []          # every script inline
    anim = _animation(html)
    z = np.array([v[2] for v in anim["/drake/ball"][".position"]])
    assert z.size >= 85 and np.ptp(z) > 0.1                  # 1.5 s at 60 frames per second
    assert "/drake/hand" in anim and "/drake/lamp" in anim


@pytest.mark.parametrize("argv, message", [
    (["play", "dribble-1dof", "--duration", "0"], "--duration 0.0 must be a finite number of seconds > 0"),
    (["play", "catch", "--record", "replay.txt"], "--record 'replay.txt' must be a file name ending in .html"),
    (["play", "catch", "--realtime-rate", "-1"], "--realtime-rate -1.0 must be a finite number >= 0"),
])
def test_cli_play_bad_arguments(argv, message, capsys):
    from diagrams.cli import main

    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and message in capsys.readouterr().err


def test_play_bad_arguments_raise_before_anything_starts():
    with pytest.raises(ValueError, match="playground name = 'dribble' is not one of"):
        P.play("dribble")
    with pytest.raises(ValueError, match=r"duration = -1.0 is outside the valid range \(0, inf\)"):
        P.play("catch", duration=-1.0)
    with pytest.raises(ValueError, match="realtime_rate = -0.5 is outside"):
        P.play("catch", realtime_rate=-0.5)
    with pytest.raises(ValueError, match="must be a file name ending in .html"):
        P.play("catch", record="x.htm")


# ---- a real browser ------------------------------------------------------------------------------

def _chromium():
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


def test_browser_drags_a_slider_and_the_dribbler_responds(meshcat, tmp_path):
    """Headless Chromium (Debian's chromium + chromium-driver) opens the playground's Meshcat
    page, whose scripts all come from the Meshcat server itself; the amplitude slider is dragged
    with the mouse to its right end; Meshcat receives the value, the hand's apex follows from the
    next cycle, and a screenshot is saved."""
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    browser, driver_path = _chromium(), shutil.which("chromedriver")
    if browser is None or driver_path is None:
        pytest.skip("no chromium executable / chromedriver on PATH (Debian: apt-get install chromium chromium-driver)")
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1280,900",
                "--enable-unsafe-swiftshader", "--use-angle=swiftshader"):
        options.add_argument(arg)
    pg = P.Dribble1DofPlayground(meshcat, realtime_rate=0.0)
    driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    try:
        driver.get(meshcat.web_url())
        deadline = time.time() + 30
        while meshcat.GetNumActiveConnections() < 1 and time.time() < deadline:
            time.sleep(0.1)
        assert meshcat.GetNumActiveConnections() >= 1
        opened = False
        while not opened and time.time() < deadline:    # the controls panel starts closed
            buttons = [b for b in driver.find_elements(By.CSS_SELECTOR, ".close-button") if b.is_displayed()]
            if buttons and buttons[0].text == "Open Controls":
                buttons[0].click()
                opened = True
            pg.step()
        row = None
        while row is None and time.time() < deadline:
            pg.step()
            for li in driver.find_elements(By.CSS_SELECTOR, "li.cr.number"):
                if li.find_elements(By.CSS_SELECTOR, ".property-name") and \
                        li.find_element(By.CSS_SELECTOR, ".property-name").text == "A [m]":
                    row = li
        assert row is not None, "the page shows no 'A [m]' slider"
        slider = row.find_element(By.CSS_SELECTOR, ".slider")
        width = slider.size["width"]
        ActionChains(driver).move_to_element_with_offset(slider, -width // 2 + 2, 0).click_and_hold() \
            .move_by_offset(width // 2, 0).move_by_offset(width, 0).release().perform()
        while meshcat.GetSliderValue("A [m]") < 0.30 - 1e-9 and time.time() < deadline:
            pg.step()
            time.sleep(0.01)
        assert meshcat.GetSliderValue("A [m]") == pytest.approx(0.30)
        t_set = pg.time
        pg.advance_to(t_set + 3 * 0.52)
        after = [c for c in pg.cycles if c["t"] > t_set]
        assert after and all(c["hand_apex"] == pytest.approx(pg.scenario.hand.z0 + 0.30, abs=1e-3) for c in after)
        for _ in range(5):
            pg.step()
        origin = meshcat.web_url().rstrip("/")
        resources = driver.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
        assert resources and all(r.startswith(origin) or r.startswith(("data:", "blob:")) for r in resources)
        shot = tmp_path / "playground.png"
        assert driver.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
    finally:
        driver.quit()
        pg.close()
