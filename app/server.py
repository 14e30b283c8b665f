"""The GraspLab viser server: connect and disconnect, one Session per browser.

Everything shared (catalogue, planning, models, the label store, training, the sim
pool) lives in ``Services``; events between sessions go through the ``Hub``.
"""

from __future__ import annotations

import logging
import signal
import threading
import time

import viser

from app.config import DEFAULT_PORT, LOCALHOST, PlannerBounds, PlannerDefaults, ServeConfig
from app.events import Hub
from app.permissions import TokenGate
from app.services import Services
from app.session import Session

__all__ = ["DEFAULT_PORT", "LOCALHOST", "GraspLabApp", "PlannerBounds", "PlannerDefaults", "ServeConfig"]
logger = logging.getLogger("grasplab.app")
SESSION_CLOSE_SECONDS = 30.0  # how long shutdown waits for a session a disconnect is closing


def _warm_hand_meshes() -> None:
    from app.candidates_view import panda_hand_parts

    try:
        panda_hand_parts()
    except Exception:  # the first selection loads them again and reports the error
        logger.warning("could not load the Panda hand meshes", exc_info=True)


class GraspLabApp:
    """Owns the viser server and the per-client sessions."""

    def __init__(self, config: ServeConfig) -> None:
        self.config = config
        # Everything that can refuse bad input (the scene, models, the label store, --select)
        # comes before the port is bound, so a refused start leaves no server behind.
        self.services = Services(config)
        try:
            self._check_select()
        except Exception:
            self.services.close()
            raise
        self.hub = Hub()
        # The selected candidate is drawn as the Panda hand: load its meshes (~1 s) before anyone selects.
        threading.Thread(target=_warm_hand_meshes, name="grasplab-hand-meshes", daemon=True).start()
        self.gate = TokenGate(config.labeling_token, config.labelers)
        self.sessions: dict[int, Session] = {}
        self._ending: set[Session] = set()  # taken out of ``sessions``, still closing
        self._closed = False
        self._sessions_lock = threading.Lock()
        self.server = viser.ViserServer(host=config.host, port=config.port, label="GraspLab", verbose=False)
        self.server.gui.configure_theme(control_width="large", show_share_button=False)
        # Nothing in the scene casts a shadow, but viser's default light renders three shadow cascades
        # every frame: in software WebGL (SwiftShader, remote viewers without a GPU) that is half of
        # each frame's cost. The picture is the same without them.
        self.server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        # Nor is there anything shiny: without the environment map the meshes (the hand, the arm) are lit by
        # the default lights alone, and in software WebGL a frame with the selected hand costs a third as
        # much (idle page: 1.7 s instead of 4.5-6 s of CPU per 5 s).
        self.server.scene.configure_environment_map(None)

        @self.server.on_client_connect
        def _(client: viser.ClientHandle) -> None:
            session = Session(client, self.services, self.hub, self.gate, self.config)
            with self._sessions_lock:
                self.sessions[client.client_id] = session
            self.hub.subscribe(session)
            session.start()

        @self.server.on_client_disconnect
        def _(client: viser.ClientHandle) -> None:
            self._end_session(client.client_id)

    def _end_session(self, client_id: int) -> None:
        """Drop a client's session and close it (it writes where its labeler left off); once."""
        with self._sessions_lock:
            session = self.sessions.pop(client_id, None)
            if session is not None:
                self._ending.add(session)
        self.hub.unsubscribe(client_id)
        if session is not None:
            try:
                session.close()
            finally:
                with self._sessions_lock:
                    self._ending.discard(session)

    def _check_select(self) -> None:
        """``--select KEY`` must name a candidate of the start scene at the default settings."""
        key = self.config.select
        if key is None:
            return
        services = self.services
        defaults = services.planner_defaults
        grasps = services.plan(services.default_scene, defaults.sample_size, defaults.seed)
        if key not in set(grasps.keys.tolist()):
            raise ValueError(
                f"--select: no candidate {key!r} in scene {services.default_scene!r} "
                f"(sample {defaults.sample_size}, seed {defaults.seed})"
            )

    @property
    def port(self) -> int:
        return self.server.get_port()

    def close(self) -> None:
        """Close every session (each writes where its labeler left off), then the server and the store; once."""
        with self._sessions_lock:
            if self._closed:
                return
            self._closed = True
            client_ids = list(self.sessions)
        for client_id in client_ids:
            self._end_session(client_id)
        # A disconnect handler may still be closing its session (waiting for the job it applies):
        # stopping the server under it would leave that job drawing into a closed event loop.
        with self._sessions_lock:
            ending = list(self._ending)
        for session in ending:
            if not session.wait_closed(SESSION_CLOSE_SECONDS):
                logger.warning("client %d: its session did not close in %.0f s", session.client_id, SESSION_CLOSE_SECONDS)
        self.server.stop()
        self.services.close()

    def serve_forever(self) -> None:
        """Block until interrupted (Ctrl-C, or SIGTERM from a service manager or `kill`)."""
        logger.info("GraspLab serving on http://%s:%d", self.config.host, self.port)
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, _interrupt)
        try:
            while True:
                time.sleep(3600.0)
        finally:
            self.close()


def _interrupt(_signum: int, _frame: object) -> None:
    """SIGTERM stops the server as Ctrl-C does, so the sessions and the store close cleanly."""
    raise SystemExit(0)  # a stop that was asked for
