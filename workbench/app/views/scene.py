"""The 3D view of one session: the vessel on the water, its trail, the set-point and north.

Frames: the earth's x points east, y north, z up, metres. Compass heading ψ
is measured clockwise from north, so the bow points along (sin ψ, cos ψ);
the meshes are built bow-along-+x, hence the vessel's yaw about z is
``π/2 − ψ``.

The world moves, not the ship. ``/vessel`` stays at the scene's origin and
only yaws (its rudder deflects). Everything fixed to the earth (the water
grid, the track and its head segment to the ship) hangs under ``/world``,
placed at −(east, north) of the ship's simulated position (what
:mod:`workbench.ship.kinematics` integrates from heading and forward speed
U). viser pays per message on its loop thread and on its sender thread, so
the ship's move costs one message however much is drawn on the water; the
compass ring, north mark, set-point course and their labels, drawn about the
ship, sit still about the origin and are sent only when the set-point
changes. The water grid jumps by whole cells (:data:`WATER_JUMP_CELLS` at a
time) inside ``/world`` as the ship sails on, so it looks endless.

The camera never follows: it looks at a fixed point by the ship, and the
user's orbit is simply the browser's camera, bounded to 0.8–4 ship lengths
from that point (:data:`ORBIT_LENGTHS`): never inside the hull, never a
speck. However long the run, and after a scenario or vessel switch, the ship
is where the camera looks: it cannot be lost from the view. The
untouched default view backs off in a narrow 3D view until the ship fits,
when the camera reports a new size; Reset camera and a vessel switch give
that default view again.

Positions the rest of the app reads (:attr:`VesselScene.position`, the
track) are in the earth frame.

The meshes are package data (``workbench.assets``, the top-level ``assets/``
folder, built by ``assets/make_meshes.py``), so an installed workbench
finds them without its checkout; in a checkout whose files are missing they
are generated on the fly by that same script.
"""

from __future__ import annotations

import json
import runpy
import time
from importlib import resources
from functools import lru_cache
from pathlib import Path

import numpy as np
import viser
import viser.transforms as tf
from viser import _messages

from workbench.ship.fleet import Look, Vessel
from workbench.app.state.track import Track

ASSETS = Path(__file__).resolve().parents[2] / "assets"
PARTS = ("hull", "superstructure", "rudder")
#: The rudder blade is drawn this many times life size (a real one is a speck at ship scale).
RUDDER_SCALE = 2.5
#: The camera looks this many ship lengths east of the ship (it sits left of centre between the panels).
CAMERA_TARGET_OFFSET = -0.1
#: The water grid jumps by this many whole cells (of half a ship length) at a time: the ship stays
#: within a ship length of the grid's centre, 11 lengths inside its edge, and the jump (one message)
#: comes a quarter as often as it would cell by cell.
WATER_JUMP_CELLS = 4
#: Least wall time between two sends of the whole trail, s.
TRAIL_REFRESH_S = 1.0
#: Least wall time between two sends of the rudder's text label, s: a readout, read at a few Hz.
RUDDER_TEXT_S = 0.25


def _asset_files():
    """The meshes' folder: the installed package ``workbench.assets``, else the checkout's ``assets/``."""
    try:
        files = resources.files("workbench.assets")
        if files.joinpath("meshes.json").is_file():
            return files
    except (ModuleNotFoundError, TypeError):
        pass
    return ASSETS


@lru_cache(maxsize=4)
def load_meshes(mesh: str) -> tuple[dict, np.ndarray]:
    """(part name → glTF bytes, rudder stock position in the vessel frame) for ``mesh``."""
    files = _asset_files()
    if files is ASSETS and (not all((ASSETS / f"{mesh}_{p}.glb").exists() for p in PARTS)
                            or not (ASSETS / "meshes.json").exists()):
        runpy.run_path(str(ASSETS / "make_meshes.py"), run_name="__main__")
    parts = {p: files.joinpath(f"{mesh}_{p}.glb").read_bytes() for p in PARTS}
    pivot = np.array(json.loads(files.joinpath("meshes.json").read_text())[mesh]["rudder_pivot_m"], dtype=float)
    return parts, pivot


def heading_to_wxyz(psi_rad: float) -> np.ndarray:
    """Quaternion (w, x, y, z) that points the bow (+x) along compass heading ψ."""
    return tf.SO3.from_z_radians(np.pi / 2 - psi_rad).wxyz


#: The compass and set-point labels, by node name (under ``/labels``).
LABEL_TEXTS = {"north": "N (0°)", "east": "E (90°)", "setpoint": "set-point course"}
#: Within this angle of north the set-point label is moved aside, clear of the "N (0°)" label.
NORTH_CLEAR_DEG = 15.0


def label_offsets(psi_set: float, radius: float) -> dict[str, np.ndarray]:
    """Offsets (east, north, up), m, from the ship of the labels of :data:`LABEL_TEXTS`, ``radius`` the
    compass ring's. The set-point label sits on its course near the ship (where the narrow view between
    the panels still shows it); a course within :data:`NORTH_CLEAR_DEG` of north would put it on the
    north label, so it is then moved 0.8 radius to port of the course (seen from astern: to the left,
    into the open water of that view; to starboard it would leave it)."""
    psi = float(psi_set) if np.isfinite(psi_set) else 0.0
    along = np.array([np.sin(psi), np.cos(psi), 0.0])
    setpoint = 1.2 * radius * along + np.array([0.0, 0.0, 1.0])
    off_north = (np.rad2deg(psi) + 180.0) % 360.0 - 180.0
    if abs(off_north) < NORTH_CLEAR_DEG:
        setpoint += 0.8 * radius * np.array([-along[1], along[0], 0.0])
    return {"north": np.array([0.0, 1.5 * radius, 0.3]), "east": np.array([1.1 * radius, 0.0, 0.3]),
            "setpoint": setpoint}


def _yaw_wxyz(angle: float) -> tuple:
    """(w, x, y, z) of a rotation by ``angle`` (rad) about +z, as plain floats."""
    return (float(np.cos(angle / 2)), 0.0, 0.0, float(np.sin(angle / 2)))


#: The message each pose property of a scene node is sent as.
_POSE_MESSAGES = {"position": _messages.SetPositionMessage, "wxyz": _messages.SetOrientationMessage}


class ChangedWrites:
    """Property writes to viser handles, made only when the value differs from the one last
    written through here. Each write is one message, and the browser's sender pays per message,
    so a pose that did not move (the water grid between cell jumps, a steady course's set-point,
    a rudder at its stop) sends nothing. ``enabled = False`` writes everything (the old cost)."""

    def __init__(self):
        self.enabled = True
        self._last: dict = {}  # (id of handle, property) → value last written

    def write(self, handle, name: str, value) -> bool:
        """``setattr(handle, name, value)`` unless ``value`` equals the last one written (a tuple
        of floats, a string or a bool); True if written."""
        key = (id(handle), name)
        if self.enabled and key in self._last and self._last[key] == value:
            return False
        make = _POSE_MESSAGES.get(name)
        impl = getattr(handle, "_impl", None)
        if make is not None and impl is not None:
            # viser's pose setters cast, compare (np.allclose) and copy again what is already a
            # tuple of floats known to differ: a fifth of the scene's time. Same state, same message.
            getattr(impl, name)[:] = value
            impl.api._queue_scene_message(make(impl.name, value))
        else:
            setattr(handle, name, value)
        self._last[key] = value
        return True

    def forget(self) -> None:
        """Write everything next time (the handles were replaced)."""
        self._last.clear()


class VesselScene:
    """Scene nodes of one client: ``/vessel`` (hull, superstructure, rudder) at the origin, the
    compass and set-point marks about it, and ``/world`` (water, trail) moved under it."""

    def __init__(self, scene: viser.SceneApi, vessel: Vessel, camera=None):
        self.scene = scene
        self.camera = camera  # the client's camera, fitted to a new view size (None: left alone)
        self.position = np.zeros(2)  # the ship's (east, north), m, as last drawn
        self._trail_revision = -1
        self.writes = ChangedWrites()
        self.rudder_text_s = RUDDER_TEXT_S  # 0: the label's text follows every update
        self._rudder_text_at = -np.inf
        scene.configure_environment_map(hdri=None)  # software WebGL stalls on the default HDRI
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.set_up_direction("+z")
        # Without an environment map the default lights leave dark paint nearly black.
        scene.add_light_ambient("/lights/ambient", intensity=0.7)
        scene.add_light_hemisphere("/lights/sky", sky_color=(200, 220, 255), ground_color=(60, 70, 90), intensity=1.0)
        self.vessel = scene.add_frame("/vessel", show_axes=False)
        self.world = scene.add_frame("/world", show_axes=False)
        self.rudder = None
        self.look = None
        self._mesh_nodes = []
        self.set_vessel(vessel)
        # The server reset this tab's camera to the default view as it connected (reset_camera); the
        # page's panels may have resized the 3D view since: the first update checks its size.
        self._target = camera_target(vessel.look.length_m)
        self._sent_orbits = [default_orbit(vessel.look.length_m)]  # reports of these are echoes
        self._fitted_size = None  # the view size the default view was last fitted to
        self._user_orbit = False  # the user has orbited since the last reset (else: the default view)

    def set_vessel(self, vessel: Vessel) -> None:
        """(Re)build the vessel meshes, water and markers for the ship's look and size."""
        look = vessel.look
        if self.look == look:
            return
        self.look = look
        self.writes.forget()  # the nodes are new
        self._rudder_text_at = -np.inf
        for node in reversed(self._mesh_nodes):  # children before parents
            node.remove()
        parts, pivot = load_meshes(look.mesh)
        self._mesh_nodes = [
            self.scene.add_glb("/vessel/hull", parts["hull"]),
            self.scene.add_glb("/vessel/superstructure", parts["superstructure"]),
        ]
        size = look.length_m
        rudder_frame = self.scene.add_frame("/vessel/rudder", show_axes=False, position=pivot)
        # The blade drawn RUDDER_SCALE× life size, and a pointer along it a fifth of the ship long,
        # so a few degrees of rudder are visible at the whole-ship zoom; the label gives the value.
        pointer = np.array([[[0.0, 0.0, 1.0], [-0.2 * size, 0.0, 1.0]]], dtype=np.float32)
        self._mesh_nodes += [rudder_frame,
                             self.scene.add_glb("/vessel/rudder/blade", parts["rudder"], scale=RUDDER_SCALE),
                             self.scene.add_line_segments("/vessel/rudder/pointer", pointer, colors=(230, 120, 20),
                                                          thickness=4.0, thickness_units="screen")]
        self.rudder_label = self.scene.add_label("/vessel/rudder_label", "δ +0.0°",
                                                 position=(pivot[0] - 0.25 * size, 0.0, 0.1 * size))
        self._mesh_nodes.append(self.rudder_label)
        self.rudder = rudder_frame
        # Water: grid lines only, placed (inside /world) at the ship's position rounded to whole
        # cells (WATER_JUMP_CELLS of them), so the grid looks endless. A shaded plane (or viser's
        # grid shader) costs a full-screen fragment pass per frame, which halves the frame rate
        # under software WebGL.
        self.grid_section = size / 2
        k = np.arange(-24, 25) * self.grid_section
        reach = k[-1]
        lines = [[[x, -reach, 0.0], [x, reach, 0.0]] for x in k] + [[[-reach, y, 0.0], [reach, y, 0.0]] for y in k]
        self.water = self.scene.add_line_segments("/world/water", np.array(lines, dtype=np.float32),
                                                  colors=(120, 170, 215), thickness=1.0, thickness_units="screen")
        radius = 0.9 * size
        ring = np.linspace(0, 2 * np.pi, 73)
        circle = np.column_stack([radius * np.sin(ring), radius * np.cos(ring), np.full_like(ring, 0.3)])
        # The compass, the set-point course and the labels sit about the ship, at the origin: the
        # ship's move costs them nothing; a new set-point turns the course and moves its label.
        self.compass = self.scene.add_frame("/compass", show_axes=False)
        self.scene.add_line_segments("/compass/ring", np.stack([circle[:-1], circle[1:]], axis=1),
                                     colors=(170, 170, 185), thickness=1.5,
                                     thickness_units="screen")
        self.scene.add_line_segments("/compass/north", np.array([[[0, 1.25 * radius, 0.3], [0, 1.45 * radius, 0.3]]]),
                                     colors=(220, 40, 40), thickness=4.0,
                                     thickness_units="screen")
        self._label_radius = radius
        self.labels = {name: self.scene.add_label(f"/labels/{name}", text, position=tuple(offset))
                       for (name, text), offset in zip(LABEL_TEXTS.items(), label_offsets(0.0, radius).values())}
        # The set-point course: a line from the ship's bow along ψ_set, three ship lengths long.
        self.setpoint = self.scene.add_frame("/compass/setpoint", show_axes=False)
        reach_set = 3.0 * size
        self.scene.add_line_segments("/compass/setpoint/line", np.array([[[0.6 * radius, 0, 0.5], [reach_set, 0, 0.5]]]),
                                     colors=(40, 200, 90), thickness=3.0,
                                     thickness_units="screen")
        self.scene.add_icosphere("/compass/setpoint/tip", radius=0.03 * size, color=(40, 200, 90),
                                 position=(reach_set, 0.0, 0.5))
        # The track in earth coordinates, inside /world (which carries it along under the ship).
        self.trail = self.scene.add_line_segments("/world/trail", np.zeros((1, 2, 3)), colors=(70, 70, 95),
                                                  thickness=2.5, thickness_units="screen")
        self.trail_head = self.scene.add_line_segments("/world/trail_head", np.zeros((1, 2, 3)), colors=(70, 70, 95),
                                                       thickness=2.5, thickness_units="screen")
        self._trail_revision = -1
        self._trail_sent_at = -np.inf
        self._trail_serial = None
        self._trail_end = None
        self._trail_head_sent = None  # (trail end, ship) of the head segment last sent
        self._marks_psi_set = None  # the set-point the marks were last placed for (None: not yet)

    def _place_marks(self, psi_set: float) -> None:
        """Turn the set-point course and place the labels (:func:`label_offsets`) for ``psi_set``:
        only when it differs from the last one placed (NaN, no set-point, equal to NaN)."""
        last = self._marks_psi_set
        if last is not None and (psi_set == last or (psi_set != psi_set and last != last)):
            return
        self._marks_psi_set = psi_set
        write = self.writes.write
        shown = bool(np.isfinite(psi_set))
        if shown:
            write(self.setpoint, "wxyz", _yaw_wxyz(np.pi / 2 - psi_set))
        write(self.setpoint, "visible", shown)
        for name, offset in label_offsets(psi_set, self._label_radius).items():
            write(self.labels[name], "position", tuple(float(v) for v in offset))
        write(self.labels["setpoint"], "visible", shown)

    def update(self, psi: float, delta: float, psi_set: float, track: Track) -> None:
        """Yaw the vessel, deflect the rudder, move the world under it (water, track), draw the
        set-point course, and fit the untouched camera to a new view size."""
        position = np.asarray(track.position, dtype=float)
        east, north = float(position[0]), float(position[1])
        write = self.writes.write
        write(self.world, "position", (-east, -north, 0.0))
        write(self.vessel, "wxyz", _yaw_wxyz(np.pi / 2 - psi))
        # Positive δ turns the trailing edge to starboard (−y in the vessel frame).
        write(self.rudder, "wxyz", _yaw_wxyz(delta))
        now = time.monotonic()
        if now - self._rudder_text_at >= self.rudder_text_s:  # the blade shows δ at once; its text at a few Hz
            if write(self.rudder_label, "text", f"rudder δ {np.rad2deg(delta):+.1f}°"):
                self._rudder_text_at = now
        self._place_marks(psi_set)
        jump = WATER_JUMP_CELLS * self.grid_section
        cell = np.round(position / jump) * jump
        write(self.water, "position", (float(cell[0]), float(cell[1]), 0.0))
        # The long trail (up to 900 segments) is resent at most once a second: each send rebuilds
        # its line in the browser, which under software WebGL slows every frame that follows.
        # A one-segment head joins its end to the ship in between. A new track (a reset) is
        # drawn at once, so no head reaches back to the old one.
        new_track = track.serial != self._trail_serial
        if track.revision != self._trail_revision and (new_track or now - self._trail_sent_at >= TRAIL_REFRESH_S):
            trail = track.trail()
            if len(trail) >= 2:
                self._trail_revision, self._trail_sent_at, self._trail_serial = track.revision, now, track.serial
                pts = np.column_stack([trail, np.full(len(trail), 0.2)]).astype(np.float32)
                self.trail.points = np.stack([pts[:-1], pts[1:]], axis=1)
                self._trail_end = trail[-1]
        if self._trail_end is not None:
            head = (float(self._trail_end[0]), float(self._trail_end[1]), east, north)
            if head != self._trail_head_sent:
                self._trail_head_sent = head
                write_points(self.trail_head, np.array([[[head[0], head[1], 0.2], [east, north, 0.2]]],
                                                       dtype=np.float32))
        self.position = position.copy()
        self._fit_camera()

    def _view_size(self) -> tuple:
        """(vertical field of view, rad; width, height, px) the camera last reported (NaN, 0, 0: none)."""
        camera = self.camera
        return (getattr(camera, "fov", np.nan), getattr(camera, "image_width", 0), getattr(camera, "image_height", 0))

    def _fit_camera(self) -> None:
        """When the camera reports a new view size and the user has not orbited since the last
        reset, back the default view off to fit it (:func:`fitted_orbit`). Nothing else: the ship
        stays where the camera looks, so the camera has nothing to follow."""
        camera = self.camera
        if camera is None or self._user_orbit:
            return
        size = self._view_size()
        if size == self._fitted_size:
            return
        self._fitted_size = size
        reported = np.asarray(camera.look_at, dtype=float)
        seen = np.asarray(camera.position, dtype=float) - reported
        length = self.look.length_m
        tol = 0.005 * length
        # The user orbits about the fixed target; a view this scene sent (or its echo) is not theirs,
        # nor is a report from before the reset arrived (viser's start-up view, another target).
        if np.linalg.norm(reported - self._target) < tol and not any(
                np.linalg.norm(seen - orbit) < tol for orbit in self._sent_orbits):
            self._user_orbit = True
            return
        orbit = fitted_orbit(length, size[0], size[1] / max(size[2], 1))
        if np.linalg.norm(reported - self._target) < tol and np.linalg.norm(seen - orbit) < tol:
            return  # already there
        move_camera(camera, self._target + orbit, self._target)
        self._sent_orbits = (self._sent_orbits + [orbit])[-SENT_ORBITS_KEPT:]

    def reset_camera(self, client: viser.ClientHandle) -> None:
        """The default view of the preset's ship, fitted to the 3D view's size (Reset camera, a
        vessel switch)."""
        length = self.look.length_m
        size = self._view_size()
        orbit = fitted_orbit(length, size[0], size[1] / max(size[2], 1))
        reset_camera(client, self.look, orbit)
        # Reports still in flight show the view before the reset: the size is not checked again
        # until it changes, so none of them is taken for the user's orbit.
        self._target = camera_target(length)
        self._sent_orbits = [default_orbit(length), orbit]
        self._fitted_size = size
        self._user_orbit = False


#: The camera's distance from its target, in ship lengths. The hull with its superstructure fits
#: in a sphere of 0.55 lengths about the ship's centre and the target is 0.1 length off it, so
#: at 0.8 the camera is always outside the hull; at 4 the ship still spans a third of the
#: 3D view at 1280×720 (75° vertical field of view, the view about half as wide as tall).
ORBIT_LENGTHS = (0.8, 4.0)
#: Orbits (camera position − target) remembered as this view's own since a reset: a report of
#: one is an echo, not the user's orbit.
SENT_ORBITS_KEPT = 4
#: The default view: astern and above, in ship lengths from the target (1.33 lengths away; the
#: camera 0.35 length east of the ship, the target 0.1 length west of it).
DEFAULT_ORBIT_LENGTHS = (0.35 - CAMERA_TARGET_OFFSET, -1.1, 0.6)


def default_orbit(length_m: float) -> np.ndarray:
    """Camera position − target of the default view, m."""
    return np.array(DEFAULT_ORBIT_LENGTHS) * length_m


#: The default view's ship spans at most this many widths of the 3D view at its distance.
MAX_VIEW_SHARE = 1.2


def fitted_orbit(length_m: float, fov: float, aspect: float) -> np.ndarray:
    """The default view's orbit, backed off along its direction until the ship spans at most
    :data:`MAX_VIEW_SHARE` of a view ``aspect`` (width / height) wide with vertical field of view
    ``fov`` (rad), and no farther than :data:`ORBIT_LENGTHS` allows. The narrow layout's 3D view
    (about 120 px beside 500 px of height at 800×500) otherwise shows a ship twice its width."""
    orbit = default_orbit(length_m)
    if not (np.isfinite(fov) and fov > 0 and np.isfinite(aspect) and aspect > 0):
        return orbit
    distance = float(np.linalg.norm(orbit))
    need = length_m / (2 * MAX_VIEW_SHARE * np.tan(fov / 2) * aspect)
    return orbit * min(max(need, distance), ORBIT_LENGTHS[1] * length_m) / distance


def camera_target(length_m: float) -> np.ndarray:
    """The point (x, y, z), m, in the scene the camera looks at: by the ship, which stays at the origin."""
    return np.array([CAMERA_TARGET_OFFSET * length_m, 0.0, 0.0])


def write_points(handle, points: np.ndarray) -> None:
    """``handle.points = points`` for line segments whose ``points`` is a new float32 array: the
    update message viser's setter queues, without its type-hint cast and its comparison with the
    old array (the caller sends only what moved)."""
    impl = getattr(handle, "_impl", None)
    if impl is None or impl.removed or points.dtype != np.float32:
        handle.points = points
        return
    impl.props.points = points
    handle._queue_update("points", points)


def move_camera(camera, position, look_at) -> None:
    """Put ``camera`` at ``position`` looking at ``look_at`` (m): the two messages viser's setters
    send (position, then look-at), without their work (an orientation from rotation
    matrices, recomputed by the browser anyway, which reports the pose back).
    A camera that is not viser's (no ``_state``) gets its attributes set."""
    position = tuple(float(v) for v in position)
    look_at = tuple(float(v) for v in look_at)
    state = getattr(camera, "_state", None)
    if state is None:
        camera.position, camera.look_at = position, look_at
        return
    if not all(np.isfinite(position + look_at)) or position == look_at:
        raise ValueError(f"camera position {position} and look-at {look_at} must be finite and apart")
    state.position, state.look_at = np.array(position), np.array(look_at)
    send = state.client._websock_connection.queue_message
    send(_messages.SetCameraPositionMessage(position))
    send(_messages.SetCameraLookAtMessage(look_at))
    state.update_timestamp = time.time()


def reset_camera(client: viser.ClientHandle, look: Look, orbit=None) -> None:
    """Look at the vessel (at the origin) from astern and above, north up-screen at heading 0:
    from ``orbit`` (camera position − target, m), by default :func:`default_orbit`.

    The browser's own orbit controls are bounded to :data:`ORBIT_LENGTHS`, so a user who
    zooms cannot put the camera inside the hull or lose the ship on the horizon.

    ``look``: the vessel's :class:`~workbench.ship.fleet.Look`.
    """
    size = look.length_m
    camera = client.camera
    camera.up_direction = (0.0, 0.0, 1.0)
    # The minimum is lowered first so that, from another ship's bounds, it never exceeds the maximum.
    camera.min_orbit_distance = 1e-3 * size
    camera.max_orbit_distance = ORBIT_LENGTHS[1] * size
    camera.min_orbit_distance = ORBIT_LENGTHS[0] * size
    aim = camera_target(size)
    camera.position = aim + (default_orbit(size) if orbit is None else np.asarray(orbit, dtype=float))
    camera.look_at = aim
