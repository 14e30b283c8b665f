"""Replaying a SimTrace in one client's 3D view: the Panda through ViserUrdf, the objects as
their visual meshes, frame by frame at 30 Hz of sim time (scaled by a speed factor).
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from pathlib import Path

import numpy as np
import trimesh
import viser
from viser.extras import ViserUrdf

from app.convert import pose_of
from sim.trace import ARM_ROBOT_URDF, TRACE_HZ, SimTrace

logger = logging.getLogger("grasplab.app")
REPLAY_ROOT = "/replay"
ROBOT_ROOT = f"{REPLAY_ROOT}/robot"
PYBULLET_DATA_PREFIX = "pybullet_data:"
PROJECT_PREFIX = "grasplab:"  # robot references to the project's URDFs (sim.hands)
HULL_PREFIX = "hull:"
HULL_COLOR = (200, 160, 90)


def _pybullet_data() -> Path:
    import pybullet_data  # data only: does not import pybullet

    return Path(pybullet_data.getDataPath())


def robot_urdf(reference: str):
    """A new yourdfpy URDF of a trace's robot, with ``package://`` mapped to pybullet_data.

    Not cached across clients: ViserUrdf poses the URDF object it is given, so each
    client's replay needs its own (concurrent replays would otherwise move one robot).
    """
    import yourdfpy

    if reference == ARM_ROBOT_URDF:
        path = _pybullet_data() / reference.removeprefix(PYBULLET_DATA_PREFIX)
    elif reference.startswith(PROJECT_PREFIX):  # the suction cup or the three-finger hand (issue 14)
        from sim.hands import resolve_robot_urdf

        path = resolve_robot_urdf(reference)
    else:  # the hand alone, cut from panda.urdf by the simulator
        from sim.robot import hand_urdf_path

        path = hand_urdf_path()
    folder = path.parent

    def handler(fname: str) -> str:
        return str(folder / fname.removeprefix("package://"))

    return yourdfpy.URDF.load(str(path), filename_handler=handler, load_meshes=True)


@functools.lru_cache(maxsize=64)
def object_mesh(urdf: str, scale: float) -> trimesh.Trimesh:
    """The visual mesh of an object URDF (in its base-link frame), scaled like pybullet does."""
    import yourdfpy

    if not urdf.startswith(PYBULLET_DATA_PREFIX):
        raise ValueError(f"replay: object {urdf!r}: only pybullet_data objects are replayed as meshes")
    path = _pybullet_data() / urdf.removeprefix(PYBULLET_DATA_PREFIX)
    mesh = yourdfpy.URDF.load(str(path)).scene.to_mesh()  # every visual, placed, as one mesh
    mesh.apply_scale(scale)
    return mesh


def robot_configuration(trace: SimTrace, frame: int, n_actuated: int) -> np.ndarray:
    """The actuated joint values of a frame: arm joints (if any) then the finger; the project's
    hands (floating or on the arm) as ``sim.hands.replay_configuration`` orders them."""
    if trace.robot_urdf.startswith(PROJECT_PREFIX):
        from sim.hands import replay_configuration

        return replay_configuration(trace.mode, trace.arm_joints[frame], trace.fingers[frame], n_actuated)
    fingers = trace.fingers[frame, :1]
    if n_actuated == 1:
        return fingers
    return np.concatenate([trace.arm_joints[frame], fingers])[:n_actuated]


class ReplayPlayer:
    """One client's replay: nodes for the robot and the objects, and a playback thread."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self.client = client
        self.trace: SimTrace | None = None
        self.frame = 0
        self.playing = False
        self.speed = 1.0
        self._robot: ViserUrdf | None = None
        self._robot_root: viser.FrameHandle | None = None
        self._objects: list[viser.SceneNodeHandle] = []
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.on_frame: list = []  # callbacks(frame) for the scrub slider
        self._urdfs: dict[str, object] = {}  # this client's own robot models, by trace reference

    @property
    def n_frames(self) -> int:
        return 0 if self.trace is None else len(self.trace.frame_steps)

    def load(self, trace: SimTrace) -> None:
        """Replace the replay nodes by those of ``trace`` and show its first frame."""
        self.clear()
        with self._lock, self.client.atomic():
            self.trace = trace
            self._robot_root = self.client.scene.add_frame(ROBOT_ROOT, show_axes=False)
            urdf = self._urdfs.get(trace.robot_urdf)
            if urdf is None:
                urdf = self._urdfs[trace.robot_urdf] = robot_urdf(trace.robot_urdf)
            self._robot = ViserUrdf(self.client, urdf, root_node_name=ROBOT_ROOT)
            for i, (urdf, scale) in enumerate(zip(trace.object_urdfs, trace.object_scales)):
                name = f"{REPLAY_ROOT}/object_{i}"
                if urdf.startswith(HULL_PREFIX):
                    handle = self.client.scene.add_mesh_simple(
                        name, vertices=trace.hull_vertices[i].astype(np.float32),
                        faces=trace.hull_faces[i].astype(np.int32), color=HULL_COLOR,
                    )
                else:
                    handle = self.client.scene.add_mesh_trimesh(name, object_mesh(urdf, float(scale)))
                self._objects.append(handle)
            self.show_frame(0)

    def show_frame(self, frame: int) -> None:
        """Pose the robot and the objects as in ``frame``."""
        with self._lock:
            trace = self.trace
            if trace is None or self._robot is None or self._robot_root is None:
                return
            frame = int(np.clip(frame, 0, self.n_frames - 1))
            self.frame = frame
            with self.client.atomic():
                wxyz, position = pose_of(trace.T_world_base[frame])
                self._robot_root.wxyz, self._robot_root.position = wxyz, position
                n_actuated = len(self._robot.get_actuated_joint_limits())
                self._robot.update_cfg(robot_configuration(trace, frame, n_actuated))
                for handle, pose in zip(self._objects, trace.object_poses[frame]):
                    handle.wxyz, handle.position = pose_of(pose)
        self.client.flush()
        for callback in self.on_frame:
            callback(frame)

    def play(self) -> None:
        """Play from the current frame (from the start if at the end), in a thread."""
        if self.trace is None:
            return
        if self.frame >= self.n_frames - 1:
            self.frame = 0
        self.playing = True
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="grasplab-replay", daemon=True)
            self._thread.start()

    def pause(self) -> None:
        self.playing = False

    def stop(self, timeout: float = 5.0) -> None:
        """Stop playback and wait for the playing thread to end (the client is going away)."""
        self.playing = False
        self._stop.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)

    def _run(self) -> None:
        try:
            while not self._stop.is_set() and self.playing:
                started = time.monotonic()
                if self.frame >= self.n_frames - 1:
                    self.playing = False
                    break
                self.show_frame(self.frame + 1)
                period = 1.0 / (TRACE_HZ * max(self.speed, 1e-3))
                self._stop.wait(max(0.0, period - (time.monotonic() - started)))
        except Exception:  # the client may disconnect mid-replay
            logger.debug("replay stopped", exc_info=True)
            self.playing = False

    def clear(self) -> None:
        """Stop playback and remove every replay node."""
        self.playing = False
        self._stop.set()
        with self._lock:
            # Removing the root removes the robot's frames and meshes with it: removing them
            # one by one as well (ViserUrdf.remove) warned once per node already gone.
            if self._robot_root is not None:
                self._robot_root.remove()
            for handle in self._objects:
                handle.remove()
            self._robot = None
            self._robot_root = None
            self._objects.clear()
            self.trace = None
            self.frame = 0
