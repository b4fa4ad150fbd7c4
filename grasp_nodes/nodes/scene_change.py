"""The scene-change handshake between the simulator and the skill executor.

A scene load or reset must not pull the scene from under a running skill. The skill executor
owns the skills' lifecycle, the simulator owns the scene, so the simulator asks:
`/skills/scene_change` (grasp_interfaces/SceneChange) BEGIN before it touches the scene — the
executor refuses ("busy: ...") while a skill runs unless asked to abort it, aborts it through
its safe stop (the simulator keeps ticking meanwhile) and holds new skills off — and END
after, with the new epoch, from which on skills start. `SceneChangeClient` is the
simulator's side; a graph without a skill executor has nobody to ask, and the change goes on.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from grasp_interfaces.srv import SceneChange

SERVICE = "skills/scene_change"  # relative: the graph's namespace (design.md "Names")
POLL_S = 0.02


class SceneChangeClient:
    """Asks the skill executor around a scene change; blocking calls for a service thread
    (the node's other callback groups must keep running: the abort needs ticks)."""

    def __init__(self, node, callback_group, stopping: Callable[[], bool]) -> None:
        self._node = node
        self._client = node.create_client(SceneChange, SERVICE, callback_group=callback_group)
        self._stopping = stopping

    def begin(self, abort_running: bool, timeout_s: float) -> tuple[bool, str]:
        """(may change, why not): False while a skill runs and abort_running is False."""
        return self._call(SceneChange.Request.BEGIN, abort_running, 0, timeout_s)

    def end(self, epoch: int, timeout_s: float) -> tuple[bool, str]:
        """Tell the executor the change is over; `epoch` 0 = the scene did not change."""
        return self._call(SceneChange.Request.END, False, epoch, timeout_s)

    def _call(self, phase: int, abort_running: bool, epoch: int,
              timeout_s: float) -> tuple[bool, str]:
        if not self._client.service_is_ready():
            return True, "no skill executor to ask"
        request = SceneChange.Request(phase=phase, abort_running=abort_running, epoch=epoch)
        future = self._client.call_async(request)
        answered = threading.Event()
        future.add_done_callback(lambda _f: answered.set())
        deadline = time.monotonic() + timeout_s
        while not answered.wait(POLL_S):
            if time.monotonic() > deadline or self._stopping():
                self._client.remove_pending_request(future)
                return False, f"the skill executor did not answer {SERVICE} within {timeout_s:g} s"
        response = future.result()
        return bool(response.success), str(response.message)
