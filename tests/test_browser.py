"""Browser test: saved previews open and render in headless Chromium.

Debian's ``/usr/bin/chromium`` (``.ci/install_browser.sh`` installs it) is driven by
the ``playwright`` package (its wheel ships its driver; no browser is downloaded):
each page is opened from its file, with every JavaScript error and every network
request recorded, and screenshot. WebGL runs on the CPU (SwiftShader).

What "rendered" means here, with no threshold tuned on the result:

- the page differs from a blank page (the WebGL background covers the canvas);
- the robot is there: the same page with the robot fully transparent (same camera,
  grid and axes) differs from it on a region that is the robot, inside the image
  and around its centre (the camera frames the robot);
- the platform disc's gold is on screen; overlay points are on screen;
- an animation moves;
- no JavaScript error, and no request leaves the file (the page is standalone).

Where Chromium or playwright is missing the tests skip, saying so; under CI
(``CI`` set) they fail instead, since ``.ci/run`` installs both.
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np
import pytest

from smarpod_pin import Pose
from smarpod_pin.preview import close_server

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--no-sandbox",  # run as root
    "--disable-gpu",
    "--use-angle=swiftshader",  # WebGL on the CPU
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
WIDTH, HEIGHT = 800, 600
TIMEOUT_MS = 60_000
BLANK = "<!DOCTYPE html><html><head><meta charset=utf-8></head><body></body></html>"

# A page is ready when every geometry object the Python side sent is a three.js
# object in the viewer's scene tree and the viewer has drawn since the last change.
READY = """([nVisuals, nOverlays]) => {
    if (typeof viewer === "undefined") return false;
    const meshcat = viewer.scene_tree.children["meshcat"];
    if (!meshcat || !meshcat.children["smarpod"]) return false;
    const loaded = (node) => node ? Object.values(node.children).filter(
        (c) => c.children["<object>"] && c.children["<object>"].object.type !== "Group").length : 0;
    return loaded(meshcat.children["smarpod"].children["visuals"]) === nVisuals
        && loaded(meshcat.children["overlays"]) === nOverlays && !viewer.needs_render;
}"""
TWO_FRAMES = "() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))"


def _missing() -> str | None:
    if not CHROMIUM.is_file():
        return f"Debian's Chromium is not installed ({CHROMIUM}); .ci/install_browser.sh installs it"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is not installed (pip install playwright; no browser download)"
    return None


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """A headless Chromium (fresh user data dir) driven by playwright."""
    reason = _missing()
    if reason is not None:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the browser test: {reason}")
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")),
            executable_path=str(CHROMIUM),
            headless=True,
            args=ARGS,
            viewport={"width": WIDTH, "height": HEIGHT},
        )
        try:
            yield ctx
        finally:
            ctx.close()
    close_server()


class Page:
    """A page opened from a file: its JavaScript errors, its requests, its screenshots."""

    def __init__(self, ctx, path: Path, n_visuals: int = 0, n_overlays: int = 0) -> None:
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page = ctx.new_page()
        self.page.on("pageerror", lambda exc: self.errors.append(f"uncaught: {exc}"))
        self.page.on(
            "console", lambda m: self.errors.append(f"console.error: {m.text}") if m.type == "error" else None
        )
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(path.as_uri(), wait_until="load", timeout=TIMEOUT_MS)
        if n_visuals:
            self.page.wait_for_function(READY, arg=[n_visuals, n_overlays], timeout=TIMEOUT_MS)
            self.page.evaluate(TWO_FRAMES)

    def shot(self, path: Path) -> np.ndarray:
        """Screenshot (H, W, 3) uint8, also written to ``path``."""
        from PIL import Image

        png = self.page.screenshot(path=str(path))
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))

    def close(self) -> None:
        self.page.close()


def _open(browser, preview, path: Path) -> Page:
    """Save ``preview`` to ``path`` and open it, waiting until every object is drawn."""
    return Page(browser, preview.save_html(path), preview.geometry_model.ngeoms, len(preview.overlays))


def _differs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pixels whose colour differs by more than 8 levels in some channel (8-bit rounding is 1)."""
    return (np.abs(a.astype(int) - b.astype(int)) > 8).any(axis=-1)


def _gold(img: np.ndarray) -> np.ndarray:
    """Pixels of the platform disc's hue: rgba (0.85, 0.70, 0.25), hue 45 deg, lit or shaded."""
    x = img.astype(float) / 255
    mx, mn = x.max(axis=-1), x.min(axis=-1)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        hue = np.degrees(np.arctan2(math.sqrt(3) * (g - b), 2 * r - g - b)) % 360
        sat = np.where(mx > 0, (mx - mn) / mx, 0)
    return (hue > 30) & (hue < 60) & (sat > 0.4) & (mx > 0.25)


def camera_of(preview) -> np.ndarray:
    return np.concatenate([preview.camera.target, preview.camera.position])


def _no_errors_and_standalone(page: Page) -> None:
    assert page.errors == []
    schemes = {u.split(":", 1)[0] for u in page.requests}
    assert schemes <= {"file", "data", "blob"}, page.requests


# -- tests ---------------------------------------------------------------------------------
def test_pose_preview_renders_the_robot_framed(browser, robot, tmp_path):
    pose = Pose.from_mm_deg(x=1.0, z=-1.0, rx=4.0, rz=10.0)
    blank_file = tmp_path / "blank.html"
    blank_file.write_text(BLANK)
    blank_page = Page(browser, blank_file)
    blank = blank_page.shot(tmp_path / "blank.png")
    blank_page.close()
    assert (blank == 255).all()  # a blank page is white

    robot_page = _open(browser, robot.preview(pose), tmp_path / "pose.html")
    img = robot_page.shot(tmp_path / "pose.png")
    _no_errors_and_standalone(robot_page)
    robot_page.close()
    # The same scene (camera, grid, axes) with the robot fully transparent.
    ghost_page = _open(browser, robot.preview(pose, opacity=0.0), tmp_path / "ghost.html")
    ghost = ghost_page.shot(tmp_path / "ghost.png")
    _no_errors_and_standalone(ghost_page)
    ghost_page.close()

    # The scene rendered: WebGL drew over (nearly) the whole canvas.
    assert _differs(img, blank).mean() > 0.9
    # The robot: a large region, wholly inside the image, around its centre.
    body = _differs(img, ghost)
    assert 0.05 < body.mean() < 0.8
    rows, cols = np.nonzero(body)
    assert rows.min() > 0 and cols.min() > 0 and rows.max() < HEIGHT - 1 and cols.max() < WIDTH - 1
    assert abs(rows.mean() / HEIGHT - 0.5) < 0.2 and abs(cols.mean() / WIDTH - 0.5) < 0.2
    # The platform disc's gold is on screen, and only where the robot is.
    gold = _gold(img)
    assert gold.mean() > 0.01
    assert (gold & body).sum() > 0.99 * gold.sum()  # (the x axis' red-to-orange line is not body)


def test_trajectory_preview_animates(browser, robot, tmp_path):
    s = np.linspace(0.0, 2 * math.pi, 41)
    P = np.zeros((41, 6))
    P[:, 0], P[:, 1], P[:, 5] = 3e-3 * np.cos(s), 3e-3 * np.sin(s), np.radians(10.0) * np.sin(s)
    preview = robot.preview_trajectory(P, fps=10.0)
    page = _open(browser, preview, tmp_path / "trajectory.html")
    n_actions, duration, t0 = page.page.evaluate(
        "[viewer.animator.actions.length, viewer.animator.duration, viewer.animator.mixer.time]"
    )
    assert n_actions == robot.visual_model.ngeoms
    assert duration == pytest.approx(preview.duration, abs=1e-9)  # 40 frames at 10 fps: 4 s
    a = page.shot(tmp_path / "trajectory_a.png")
    page.page.wait_for_timeout(700)  # 7 frames of the 4 s loop later
    b = page.shot(tmp_path / "trajectory_b.png")
    t1 = page.page.evaluate("viewer.animator.mixer.time")
    _no_errors_and_standalone(page)
    page.close()
    assert t1 > t0
    assert _differs(a, b).mean() > 0.002  # the platform and the legs moved


def test_point_cloud_and_hull_overlays_are_drawn(browser, robot, tmp_path):
    g = np.linspace(-6e-3, 6e-3, 7)
    grid = np.stack(np.meshgrid(g, g, g), axis=-1).reshape(-1, 3) + [0.0, 0.0, 0.045]
    # The same scene bounds (so the same camera) with the overlays invisible.
    bare = robot.preview()
    bare.add_points(grid, (0.0, 0.0, 1.0), size=1e-7, name="cloud")
    bare.add_hull(grid + [0.03, 0.0, 0.0], opacity=0.0, name="hull")
    shown = robot.preview()
    shown.add_points(grid, (1.0, 0.0, 0.0), size=1.2e-3, name="cloud")
    shown.add_hull(grid + [0.03, 0.0, 0.0], colour=(0.1, 0.8, 0.1), opacity=0.6, name="hull")
    imgs = []
    for name, preview in (("bare", bare), ("overlays", shown)):
        page = _open(browser, preview, tmp_path / f"{name}.html")
        imgs.append(page.shot(tmp_path / f"{name}.png"))
        _no_errors_and_standalone(page)
        page.close()
    bare_img, shown_img = (img.astype(int) for img in imgs)
    assert np.array_equal(camera_of(bare), camera_of(shown))

    def red(i):
        return (i[..., 0] > 150) & (i[..., 1] < 60) & (i[..., 2] < 60)

    def green(i):
        return (i[..., 1] > i[..., 0] + 40) & (i[..., 1] > i[..., 2] + 40)

    # Pixels of the overlays' colours that the bare scene does not have (the ruby rotules are red too).
    assert (red(shown_img) & ~red(bare_img)).sum() > 300
    assert (green(shown_img) & ~green(bare_img)).sum() > 300
