"""``uamqp animate`` in a real browser: the page, loaded by headless Chromium from the file
alone, draws the robot and the EE path (pixels of their colours that differ from the sky
gradient behind them) in both views, and its own controls (play/pause, time slider, time,
"fit UAV" / "fit EE") exist in the DOM after its script ran; on a run with a ``collision:``
section the collision shapes are drawn (and hidden by their toggle), and the closest pair's
readout shows the frame's pair and distance.

Needs the system Chromium (Debian: ``apt-get install chromium``); skips, saying so, without
it. WebGL runs on SwiftShader (software), so no GPU is needed."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("meshcat", reason="the animation needs the viz extra")
Image = pytest.importorskip("PIL.Image", reason="reading the screenshot needs Pillow")

from paper_paths import SHORT  # noqa: E402

from uamqp.cli import main  # noqa: E402
from uamqp.reports.animate import (  # noqa: E402
    COLLISION_IDS,
    COLORS,
    CONTROL_IDS,
    animate_results,
    collision_data_of,
    decode_commands,
)

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
WINDOW = (1000, 700)
PANEL_ROWS = 130  # the legend and controls panel at the top of the page (its swatches too)
pytestmark = pytest.mark.slow


def _browser() -> str:
    for name in (os.environ.get("UAMQP_CHROMIUM"), *BROWSERS):
        if name and shutil.which(name):
            return shutil.which(name)
    pytest.skip("no Chromium on this machine (Debian: apt-get install chromium; or set "
                "UAMQP_CHROMIUM to the browser's path): the page is not checked in a browser")


def _chromium(tmp_path: Path, url: str, *args: str) -> subprocess.CompletedProcess:
    cmd = [_browser(), "--headless", "--no-sandbox", "--hide-scrollbars", "--mute-audio",
           "--use-gl=swiftshader", "--enable-unsafe-swiftshader", "--no-first-run",
           f"--user-data-dir={tmp_path / 'profile'}", f"--window-size={WINDOW[0]},{WINDOW[1]}",
           "--virtual-time-budget=4000", *args, url]
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=240, check=True)
    except subprocess.TimeoutExpired:
        pytest.fail(f"Chromium did not finish within 240 s: {' '.join(cmd)}")


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> tuple[Path, int]:
    """(the animation of a short paper run, the number of its scene commands)."""
    _browser()  # skip before running anything
    d = tmp_path_factory.mktemp("browser")
    (d / "sc.yaml").write_text(SHORT)
    assert main(["run", str(d / "sc.yaml"), "--out", str(d / "run"), "--quiet", "--no-plots"]) == 0
    out = d / "anim.html"
    animate_results(d / "run", out)
    return out, len(decode_commands(out.read_text(encoding="utf-8")))


def _screenshot(tmp_path: Path, page: Path, fragment: str) -> np.ndarray:
    png = tmp_path / f"shot_{fragment.replace('&', '_').replace('=', '_')}.png"
    _chromium(tmp_path, f"{page.as_uri()}#{fragment}", f"--screenshot={png}")
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert img.shape[:2] == (WINDOW[1], WINDOW[0])
    return img[PANEL_ROWS:]  # the scene below the panel


def _rgb(color: int) -> np.ndarray:
    return np.array([(color >> 16) & 0xFF, (color >> 8) & 0xFF, color & 0xFF])


def _inset(scene: np.ndarray) -> np.ndarray:
    """The magnified inset: 34 % of the window's width and height, bottom right (10 px in)."""
    h, w = int(0.34 * WINDOW[1]), int(0.34 * WINDOW[0])
    return scene[-h - 10 + 4:-10 - 4, -w - 10 + 4:-10 - 4]


def _counts(scene: np.ndarray) -> dict[str, int]:
    """Pixels of the scene that differ from the background (meshcat's sky is a vertical
    gradient: one colour per row, the row's median), and those of the robot's and the
    path's colours."""
    background = np.median(scene, axis=1, keepdims=True)
    differ = np.abs(scene - background).max(axis=2) > 40
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    red = np.abs(scene - _rgb(COLORS["path_ee"])).max(axis=2) < 40  # unlit: its own colour
    joints = (r > 170) & (g > 90) & (g < 200) & (b < 110)  # lit orange spheres
    hub = (r < 90) & (g < 90) & (b < 100) & (np.abs(b - r) < 30)  # dark grey, not navy sky
    return {"differ": int(differ.sum()), "red": int((red & differ).sum()),
            "joints": int((joints & differ).sum()), "hub": int((hub & differ).sum())}


def test_robot_and_path_are_drawn_in_both_views(page, tmp_path):
    html, _ = page
    shot = _screenshot(tmp_path, html, "t=0.3")
    uav, inset = _counts(shot), _counts(_inset(shot))
    ee = _counts(_screenshot(tmp_path, html, "fit-ee&t=0.3"))
    n = (WINDOW[1] - PANEL_ROWS) * WINDOW[0]
    # "fit UAV": the UAV hub and the arm's joints, and the red EE path and EE
    assert uav["hub"] > 0.005 * n and uav["joints"] > 0.001 * n, uav
    assert uav["red"] > 50, uav
    assert 0.02 * n < uav["differ"] < 0.9 * n, uav
    # "fit EE": the path magnified, many times more red than in the whole-robot view (outside
    # its inset); and magnified in that inset too
    main_red = uav["red"] - inset["red"]
    assert ee["red"] > 5 * main_red and ee["red"] > 0.002 * n, (uav, inset, ee)
    assert inset["red"] > 2 * main_red and inset["red"] > 0.002 * inset_px(), (uav, inset)


def inset_px() -> int:
    return int(0.34 * WINDOW[1]) * int(0.34 * WINDOW[0])


def test_controls_exist_after_the_script_ran(page, tmp_path):
    html, n_commands = page
    dom = _chromium(tmp_path, f"{html.as_uri()}#fit-ee&t=0.3", "--dump-dom").stdout
    for element_id in CONTROL_IDS.values():
        assert f'id="{element_id}"' in dom, element_id
    # the script got to its end (every scene command replayed), took the view and the time
    # from the address and paused there
    assert f'data-uamqp-ready="{n_commands}"' in dom
    assert 'data-uamqp-view="fit_ee"' in dom
    assert '<span id="uamqp-time">0.30</span>' in dom
    assert '<button id="uamqp-play" type="button">play</button>' in dom
    assert '<button id="uamqp-fit-ee" type="button" class="on">' in dom
    assert '<div id="uamqp-inset" style="display: none;">' in dom  # no inset in "fit EE"


# -- collision shapes --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def collision_page(tmp_path_factory) -> tuple[Path, dict]:
    """(the animation of arm7_rotor_strike shortened to 1.2 s, its collision data)."""
    import yaml

    from uamqp.scenarios import load_scenario

    _browser()
    root = Path(__file__).resolve().parent.parent
    data = load_scenario(root / "scenarios/spatial/arm7_rotor_strike.yaml").resolved()
    data["trajectory"].update(half_duration_s=0.6, accel_time_s=0.15, displacement_m=[
        0.3 * x for x in data["trajectory"]["displacement_m"]])
    d = tmp_path_factory.mktemp("browser_collision")
    (d / "sc.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    assert main(["run", str(d / "sc.yaml"), "--out", str(d / "run"), "--quiet", "--no-plots"]) == 0
    out = d / "anim.html"
    animate_results(d / "run", out)
    return out, collision_data_of(out.read_text(encoding="utf-8"))


COLLISION_PANEL_EXTRA = 50


def _frame(data: dict) -> tuple[float, int]:
    """(time, index) of a frame in the middle of the run."""
    k = len(data["t"]) // 2
    return data["t"][k], k


def test_collision_shapes_are_drawn_and_toggled(collision_page, tmp_path):
    html, data = collision_page
    t, k = _frame(data)
    # the panel is two lines taller (shapes legend, closest pair readout with its swatch)
    on = _screenshot(tmp_path, html, f"t={t!r}")[COLLISION_PANEL_EXTRA:]
    off = _screenshot(tmp_path, html, f"t={t!r}&shapes=off")[COLLISION_PANEL_EXTRA:]
    n = on.shape[0] * on.shape[1]
    changed = np.abs(on - off).max(axis=2) > 30
    # the shapes cover a good part of the robot (its rotor disks span ~0.8 m)
    assert 0.01 * n < changed.sum() < 0.6 * n, changed.sum()
    # the closest pair's marker, drawn on top in its unlit colour of the frame's distance
    d = data["distance_m"][k]
    key = ("safety" if d < data["safety_m"] else "influence" if d <= data["influence_m"]
           else "clear")
    marker = np.abs(on - _rgb(data["colors"][key])).max(axis=2) < 12
    assert marker.sum() > 20, (key, d, marker.sum())
    assert (np.abs(off - _rgb(data["colors"][key])).max(axis=2) < 12).sum() > 20  # shown too


def test_collision_toggle_and_readout_in_the_dom(collision_page, tmp_path):
    html, data = collision_page
    t, k = _frame(data)
    dom = _chromium(tmp_path, f"{html.as_uri()}#t={t!r}", "--dump-dom").stdout
    for element_id in COLLISION_IDS.values():
        assert f'id="{element_id}"' in dom, element_id
    assert 'data-uamqp-shapes="on"' in dom
    assert '<button id="uamqp-shapes" type="button" class="on">shapes</button>' in dom
    pair = data["pairs"][data["pair"][k]]
    assert f'<span id="uamqp-closest-pair">{pair}</span>' in dom
    assert f'<span id="uamqp-closest-mm">{1000 * data["distance_m"][k]:.1f}</span>' in dom
    dom = _chromium(tmp_path, f"{html.as_uri()}#t={t!r}&shapes=off", "--dump-dom").stdout
    assert 'data-uamqp-shapes="off"' in dom
    assert '<button id="uamqp-shapes" type="button" class="">shapes</button>' in dom
