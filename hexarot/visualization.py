"""Meshcat views of any mechanism: live viewer, playback, HTML animations, notebook cells.

The robot (a :class:`hexarot.core.Mechanism`, or the paper's :class:`hexarot.Hexarot`) is
drawn by Pinocchio's :class:`pinocchio.visualize.MeshcatVisualizer` from the visual
GeometryModel of its URDF (primitives with URDF materials load as they are in pin 4.1).
Configurations and task poses are the robot's own: Pinocchio's order and the task
coordinates for a Mechanism (poses solved by its inverse kinematics, each frame warm-started
from the last), the paper's 24 coordinates and its closed-form IK for a Hexarot.

A :class:`Viewer` either talks to a meshcat server (started for it, or an existing one given
by ``zmq_url``) or, with ``offline=True``, records the scene in-process: no server,
no port, no browser, and :meth:`Viewer.static_html` still returns a self-contained page. The
offline mode is what :func:`animation_html` and :func:`inline_viewer` use, so they work in a
notebook executed headless (nbclient) and in CI.

Scene layout (meshcat paths under ``/meshcat``): ``hexarot/visuals/*`` the robot,
``hexarot/platform_frame`` the task frame's triad, ``paths/<name>`` polylines.
"""

from __future__ import annotations

import base64
import time
from collections.abc import Sequence
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
import zmq
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk
from pinocchio.visualize import MeshcatVisualizer

from .core.mechanism import Mechanism
from .errors import (
    ClosureError,
    DescriptionError,
    HexarotError,
    InvalidInputError,
    UnreachablePoseError,
)
from .geometry import NOMINAL_POSE

__all__ = [
    "Viewer",
    "OfflineWindow",
    "animation_html",
    "write_animation_html",
    "inline_viewer",
    "set_camera",
]

ROOT = "hexarot"
PATHS = "paths"
#: Default camera: orbit target and eye position, world frame (m).
CAMERA_TARGET = (0.0, 0.0, 0.3)
CAMERA_POSITION = (0.6, -0.5, 0.65)
ACTUAL_COLOR = 0xD62728
DESIRED_COLOR = 0x1F77B4

Color = int | str | Sequence[float]


# ---- an in-process meshcat "window": the scene tree without a server ---------------------
class OfflineWindow:
    """Stands in for ``meshcat.visualizer.ViewerWindow``: keeps the scene tree in memory.

    It stores the same msgpack blobs a meshcat server would and assembles the same kind of
    self-contained page (viewer script + base64-encoded commands) on :meth:`get_scene`.
    """

    web_url = None
    zmq_url = None
    server_proc = None

    def __init__(self) -> None:
        self.tree = SceneTree()

    def send(self, command) -> None:
        data = command.lower()
        blob = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if kind == "delete":
            if not path:
                self.tree = SceneTree()
                return
            parent = find_node(self.tree, path[:-1])
            parent.pop(path[-1], None)
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = blob
            node.properties = []
        elif kind == "set_transform":
            node.transform = blob
        elif kind == "set_property":
            node.properties.append(blob)
        elif kind == "set_animation":
            node.animation = blob
        else:  # capture_image and friends need a browser
            raise HexarotError(f"meshcat command {kind!r} needs a live meshcat server")

    def get_scene(self) -> str:
        blobs: list[bytes] = []
        animations: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                blobs.append(node.object)
            blobs.extend(node.properties)
            if node.transform is not None:
                blobs.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return _page(blobs + animations)

    def get_image(self):
        raise HexarotError("an offline viewer has no browser to take an image from")

    def open(self):
        raise HexarotError("an offline viewer has no server to open; use static_html()")

    def close(self) -> None:
        pass


def _page(blobs: list[bytes]) -> str:
    script = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
    encoded = (base64.b64encode(b).decode("ascii") for b in blobs)
    commands = "\n".join(f"viewer.handle_command_bytearray(_decode('{e}'));" for e in encoded)
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>hexarot</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<script>{script}</script>
<script>
function _decode(b64) {{
  const s = atob(b64); const out = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
  return out;
}}
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
</script>
</body>
</html>
"""


# ---- input checks ---------------------------------------------------------------------
def _array(x, shape: tuple, name: str) -> np.ndarray:
    """``x`` as a float array of ``shape`` (``None`` entries: any length >= 1)."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be numeric: {exc}") from exc
    ok = a.ndim == len(shape) and all(
        n >= 1 if s is None else n == s for n, s in zip(a.shape, shape, strict=False)
    )
    if not ok:
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise InvalidInputError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} contains non-finite values")
    return a


def _trajectory(times, poses, size: int = 6) -> tuple[np.ndarray, np.ndarray]:
    t = _array(times, (None,), "times")
    p = _array(poses, (None, size), "poses")
    if p.shape[0] != t.size:
        raise InvalidInputError(f"times has {t.size} samples but poses has {p.shape[0]}")
    if t.size > 1 and np.any(np.diff(t) <= 0.0):
        raise InvalidInputError("times must be strictly increasing")
    return t, p


def _path_points(points, name: str) -> np.ndarray:
    """``(N, 3)`` points, or the positions of ``(N, 6)`` poses."""
    a = np.asarray(points, dtype=float) if points is not None else None
    if a is not None and a.ndim == 2 and a.shape[1] == 6:
        a = a[:, :3]
    return _array(a, (None, 3), name)


def _color(color: Color) -> int:
    if isinstance(color, (int, np.integer)) and not isinstance(color, bool):
        if 0 <= int(color) <= 0xFFFFFF:
            return int(color)
    elif isinstance(color, str):
        s = color.lstrip("#")
        if len(s) == 6:
            try:
                return int(s, 16)
            except ValueError:
                pass
    else:
        try:
            rgb = np.asarray(color, dtype=float)
        except (TypeError, ValueError):
            rgb = np.array([])
        if rgb.shape in ((3,), (4,)) and np.all((rgb >= 0) & (rgb <= 1)):
            r, g, b = (int(round(255 * c)) for c in rgb[:3])
            return (r << 16) | (g << 8) | b
    raise InvalidInputError(
        f"color must be 0xRRGGBB, '#rrggbb' or 3 floats in [0, 1], got {color!r}"
    )


def _positive(x: float, name: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a number, got {x!r}") from exc
    if not np.isfinite(v) or v <= 0.0:
        raise InvalidInputError(f"{name} must be a positive number, got {x!r}")
    return v


def _check_server(zmq_url: str, timeout: float) -> None:
    """Raise HexarotError unless a meshcat server answers at ``zmq_url`` within ``timeout``."""
    if not isinstance(zmq_url, str):
        raise InvalidInputError("zmq_url must be a string like 'tcp://127.0.0.1:6000'")
    sock = zmq.Context.instance().socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    sock.setsockopt(zmq.SNDTIMEO, int(timeout * 1000))
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        sock.recv()
    except zmq.ZMQError as exc:
        raise HexarotError(
            f"no meshcat server answers at {zmq_url!r} within {timeout:g} s ({exc}); start one "
            "with `meshcat-server` or pass zmq_url=None"
        ) from exc
    finally:
        sock.close()


def _resample(times: np.ndarray, poses: np.ndarray, fps: float) -> np.ndarray:
    """Poses at ``times[0] + k / fps`` (linear interpolation), covering the whole span."""
    n = int(np.floor((times[-1] - times[0]) * fps + 1e-9)) + 1
    t = times[0] + np.arange(n) / fps
    return np.column_stack([np.interp(t, times, poses[:, j]) for j in range(poses.shape[1])])


def set_camera(vis: meshcat.Visualizer, target=CAMERA_TARGET, position=CAMERA_POSITION) -> None:
    """Point meshcat's default camera at ``target`` from ``position`` (world frame, m).

    meshcat 0.3.2's camera always orbits the scene origin, so the scene (``/meshcat``, grid and
    axes) is shifted by ``-target`` for display; drawn objects keep their world coordinates.
    """
    target = _array(target, (3,), "target")
    position = _array(position, (3,), "position")
    d = position - target
    if np.linalg.norm(d) < 1e-6:
        raise InvalidInputError("camera position and target coincide")
    shift = pin.SE3(np.eye(3), -target).homogeneous
    for node in ("/meshcat", "/Grid", "/Axes"):
        vis[node].set_transform(shift)
    # the camera node is y-up: world (x, y, z) is (x, z, -y) there
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(d[0]), float(d[2]), float(-d[1])]
    )


# ---- what a viewer needs of a robot ---------------------------------------------------------
class _View:
    """A robot as the viewer sees it: its Pinocchio model and URDF, its own configuration
    vector (``nq`` entries), the map to Pinocchio's order, its IK and where to look."""

    def __init__(self, robot):
        if isinstance(robot, Mechanism):
            self.model, self.urdf = robot.model, robot.urdf
            self.package_dir = str(robot.description.urdf_path.parent)
            self.nq = robot.model.nq
            self.to_pinocchio = np.asarray
            self.task_size = robot.task.size
            self.task_frame = robot.task_frame_id
            self.home = robot.q_reference.copy()
            self._mech = robot
        elif hasattr(robot, "closed_loop"):  # the paper's Hexarot: 24 coordinates, its IK
            self.model, self.urdf = robot.model, robot.urdf
            self.package_dir = None
            self.nq, self.task_size = 24, 6
            self.to_pinocchio = robot.to_pinocchio
            clm = getattr(robot, "closed_loop", None)
            self.task_frame = (clm.platform_frame if clm is not None
                               else robot.model.getFrameId("platform"))
            try:
                self.home = robot.configuration(getattr(robot, "nominal_pose", NOMINAL_POSE))
            except UnreachablePoseError:  # a geometry that cannot reach home: the zero state
                self.home = np.zeros(24)
            self._mech = None
        else:
            raise InvalidInputError(f"a viewer shows a hexarot.core.Mechanism or a "
                                    f"hexarot.Hexarot, got {type(robot).__name__}")
        self._robot = robot
        #: the task frame's triad (m): the paper's 0.15, else a fifth of the machine's size
        self.triad = 0.15

    def configure(self, pose: np.ndarray, last: np.ndarray | None) -> np.ndarray:
        """The robot's configuration at task ``pose`` (from ``last``, the previous one)."""
        if self._mech is None:
            return self._robot.configuration(pose)
        try:
            return self._mech.inverse_kinematics(pose, guess=last, return_configuration=True)[1]
        except ClosureError as exc:
            raise UnreachablePoseError(f"the viewer cannot place the task at {pose}: "
                                       f"{exc}") from exc

    def camera(self, placements: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Orbit target and eye (m): the paper's defaults for the paper's machine, else the
        centre of the box around the visuals and joints at home, seen from the same direction
        1.1 box diagonals away."""
        if self._mech is None:
            return np.array(CAMERA_TARGET), np.array(CAMERA_POSITION)
        mech = self._mech
        pin.forwardKinematics(mech.model, mech.data, self.home)
        pts = np.array([t[:3, 3] for t in placements]
                       + [m.translation for m in mech.data.oMi[1:]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre = 0.5 * (lo + hi)
        size = max(float(np.linalg.norm(hi - lo)), 1e-3)
        self.triad = 0.2 * size
        # the paper's default eye is 1.1 diagonals of its machine away, from this direction
        d = np.array(CAMERA_POSITION) - np.array(CAMERA_TARGET)
        return centre, centre + d / np.linalg.norm(d) * 1.1 * size


# ---- the viewer -----------------------------------------------------------------------
class Viewer:
    """A mechanism in meshcat.

    Args:
        robot: a :class:`hexarot.core.Mechanism` (configurations in Pinocchio's order, poses
            in its task coordinates) or a :class:`hexarot.Hexarot` (the paper's 24
            coordinates and poses).
        zmq_url: an existing meshcat server (``tcp://127.0.0.1:6000``); ``None`` starts one.
        open: open the page in the system's web browser.
        offline: no server at all; the scene is kept in-process for :meth:`static_html`.
        connect_timeout: s to wait for the server at ``zmq_url`` to answer (HexarotError if
            it does not; meshcat itself would wait forever).
    """

    def __init__(
        self,
        robot,
        zmq_url: str | None = None,
        open: bool = False,
        *,
        offline: bool = False,
        connect_timeout: float = 5.0,
    ):
        if offline and (zmq_url is not None or open):
            raise InvalidInputError("an offline viewer takes neither zmq_url nor open=True")
        self.robot = robot
        self._view = view = _View(robot)
        self.model = view.model
        self.data = self.model.createData()
        try:
            self.visual_model = (
                pin.buildGeomFromUrdfString(self.model, view.urdf, pin.GeometryType.VISUAL)
                if view.package_dir is None else
                pin.buildGeomFromUrdfString(self.model, view.urdf, pin.GeometryType.VISUAL,
                                            package_dirs=[view.package_dir]))
        except (RuntimeError, ValueError) as exc:
            raise DescriptionError(
                f"cannot build the visual geometry from the URDF: {exc}"
            ) from exc
        self.visual_data = pin.GeometryData(self.visual_model)
        if offline:
            self.vis = meshcat.Visualizer(window=OfflineWindow())
        else:
            if zmq_url is not None:
                _check_server(zmq_url, _positive(connect_timeout, "connect_timeout"))
            self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        self._owns_server = self.vis.window.server_proc is not None
        self.viz = MeshcatVisualizer(self.model, None, self.visual_model)
        self.viz.initViewer(viewer=self.vis, open=open)
        self.viz.loadViewerModel(rootNodeName=ROOT)
        self._nodes = [
            self.viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
            for g in self.visual_model.geometryObjects
        ]
        self._platform = view.task_frame
        self._triad = False
        self.q: np.ndarray | None = None
        #: the default camera (target, eye), m: framed on the robot at home
        self.camera = view.camera(self._placements(view.home)[0])
        self.set_camera()
        self.display_configuration(view.home)

    @property
    def q_paper(self) -> np.ndarray | None:
        """The configuration shown (the robot's own order; the paper's for a Hexarot)."""
        return self.q

    # ---- server ------------------------------------------------------------------------
    @property
    def url(self) -> str | None:
        """The meshcat page (``None`` for an offline viewer)."""
        return self.vis.window.web_url

    @property
    def zmq_url(self) -> str | None:
        return self.vis.window.zmq_url

    def close(self) -> None:
        """Stop the meshcat server if this viewer started it."""
        proc = self.vis.window.server_proc
        if self._owns_server and proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        self._owns_server = False

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def static_html(self) -> str:
        """A self-contained HTML page of the current scene (and animation, if set)."""
        return self.vis.static_html()

    # ---- scene -------------------------------------------------------------------------
    def set_camera(self, target=None, position=None) -> None:
        """Orbit ``target`` from ``position`` (world frame, m; default :attr:`camera`)."""
        set_camera(self.vis, self.camera[0] if target is None else target,
                   self.camera[1] if position is None else position)

    def _placements(self, q: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """World transforms (4x4) of every visual node and of the task frame."""
        q_pin = self._view.to_pinocchio(q)
        pin.forwardKinematics(self.model, self.data, q_pin)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.visual_model, self.visual_data)
        out = []
        for g, m in zip(self.visual_model.geometryObjects, self.visual_data.oMg, strict=True):
            t = m.homogeneous.copy()
            t[:3, :3] = t[:3, :3] @ np.diag(g.meshScale)
            out.append(t)
        return out, self.data.oMf[self._platform].homogeneous.copy()

    def display_configuration(self, q) -> None:
        """Show a configuration (the robot's own order: Pinocchio's for a Mechanism, the
        paper's 24 coordinates for a Hexarot)."""
        q = _array(q, (self._view.nq,), "q")
        transforms, platform = self._placements(q)
        for node, t in zip(self._nodes, transforms, strict=True):
            self.vis[node].set_transform(t)
        if self._triad:
            self.vis[f"{ROOT}/platform_frame"].set_transform(platform)
        self.q = q

    def display_pose(self, pose) -> np.ndarray:
        """Show the task frame at ``pose`` (the robot's task coordinates; IK from the
        configuration shown); returns the configuration.

        Raises UnreachablePoseError if the IK cannot place the task at ``pose``.
        """
        p = _array(pose, (self._view.task_size,), "pose")
        q = self._view.configure(p, self.q)
        self.display_configuration(q)
        return q

    def draw_platform_frame(self, scale: float | None = None) -> None:
        """A red/green/blue triad at the task frame, following it; ``scale`` (m) defaults
        to 0.15 for the paper's machine and a fifth of the machine's size otherwise."""
        scale = self._view.triad if scale is None else _positive(scale, "scale")
        self.vis[f"{ROOT}/platform_frame"].set_object(mg.triad(scale))
        self._triad = True
        if self.q is not None:
            self.display_configuration(self.q)

    def draw_path(self, name: str, points, color: Color = DESIRED_COLOR) -> None:
        """A polyline through ``points`` ``(N, 3)`` (or the positions of ``(N, 6)`` poses)."""
        if not isinstance(name, str) or not name or "/" in name:
            raise InvalidInputError(f"path name must be a non-empty string without '/': {name!r}")
        pts = _path_points(points, "points")
        if pts.shape[0] < 2:
            pts = np.vstack([pts, pts])
        self.vis[f"{PATHS}/{name}"].set_object(
            mg.Line(
                mg.PointsGeometry(pts.T.astype(np.float32)),
                mg.LineBasicMaterial(color=_color(color), linewidth=2),
            )
        )

    def delete_path(self, name: str) -> None:
        self.vis[f"{PATHS}/{name}"].delete()

    # ---- motion ------------------------------------------------------------------------
    def play(
        self, times, poses, desired=None, speed: float = 1.0, fps: float = 30.0, trace: bool = True
    ) -> None:
        """Play a trajectory at ``speed`` times real time (sleep-based), tracing its path.

        Args:
            times: ``(N,)`` s, increasing. poses: ``(N, n_task)`` task poses (the
                robot's task coordinates; ``(N, 6)`` for the paper's machine).
            desired: optional ``(M, 3)`` points or ``(M, 6)`` poses of the desired path.
            fps: display rate; samples in between are skipped.
        """
        t, p = _trajectory(times, poses, self._view.task_size)
        speed = _positive(speed, "speed")
        period = 1.0 / _positive(fps, "fps")
        if desired is not None:
            self.draw_path("desired", desired, DESIRED_COLOR)
        start = time.perf_counter()
        i = 0
        while True:
            elapsed = (time.perf_counter() - start) * speed
            i = max(i, int(np.searchsorted(t, t[0] + elapsed, side="right")) - 1)
            i = min(i, t.size - 1)
            self.display_pose(p[i])
            if trace:
                step = max(1, (i + 1) // 2000)
                self.draw_path("actual", np.vstack([p[: i + 1 : step, :3], p[i, :3]]), ACTUAL_COLOR)
            if i == t.size - 1:
                break
            next_wall = start + (t[i + 1] - t[0]) / speed
            time.sleep(max(0.0, min(period, next_wall - time.perf_counter())))

    def animation(
        self, times, poses, desired=None, fps: float = 30.0, repetitions: int = 1, play: bool = True
    ) -> Animation:
        """Set a meshcat Animation of the trajectory (resampled at ``fps``) on the viewer.

        The actual path (red) and ``desired`` (blue; ``(M, 3)`` points or ``(M, 6)`` poses) are
        drawn as static lines. Poses are resampled by linear interpolation and solved by IK
        (UnreachablePoseError if one is out of reach). Returns the Animation.
        """
        t, p = _trajectory(times, poses, self._view.task_size)
        fps = _positive(fps, "fps")
        if not isinstance(repetitions, (int, np.integer)) or repetitions < 1:
            raise InvalidInputError(f"repetitions must be a positive integer, got {repetitions!r}")
        frames = _resample(t, p, fps)
        qs, last = [], self.q
        for f in frames:  # all IK first: fail before drawing
            last = self._view.configure(f, last)
            qs.append(last)
        if desired is not None:
            self.draw_path("desired", desired, DESIRED_COLOR)
        self.draw_path("actual", p[:, :3], ACTUAL_COLOR)
        anim = Animation(default_framerate=fps)
        for k, q in enumerate(qs):
            transforms, platform = self._placements(q)
            frame = anim.at_frame(self.vis, k)
            for node, tr in zip(self._nodes, transforms, strict=True):
                frame[node].set_transform(tr)
            if self._triad:
                frame[f"{ROOT}/platform_frame"].set_transform(platform)
        self.display_configuration(qs[0])
        self.vis.set_animation(anim, play=play, repetitions=int(repetitions))
        return anim


# ---- functions ------------------------------------------------------------------------
def animation_html(robot, times, poses, desired=None, fps: float = 30.0) -> str:
    """A self-contained HTML page playing the trajectory (no server, no browser needed)."""
    viewer = Viewer(robot, offline=True)
    viewer.draw_platform_frame()
    viewer.animation(times, poses, desired=desired, fps=fps)
    return viewer.static_html()


def write_animation_html(robot, times, poses, path, desired=None, fps: float = 30.0) -> Path:
    """Write :func:`animation_html` to ``path``; returns the path."""
    path = Path(path)
    html = animation_html(robot, times, poses, desired=desired, fps=fps)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path


def inline_viewer(robot, pose=None, height: int = 400):
    """An ``IPython.display.HTML`` cell showing the robot at ``pose`` (default: nominal).

    Built offline (meshcat's static snapshot in an iframe), so it works in a notebook run
    headless by nbclient, where no meshcat server can be opened. The scene stays interactive
    (orbit, zoom) but is a snapshot.
    """
    viewer = Viewer(robot, offline=True)
    if pose is not None:
        viewer.display_pose(pose)
    viewer.draw_platform_frame()
    return viewer.vis.render_static(height=int(_positive(height, "height")))
