"""Every service request gets an answer, even when its callback has a bug.

A service callback that raises sends no response: rclpy drops the request and the caller
waits forever (or until its own timeout) — one malformed request then looks like a dead node.
Nodes refuse bad input with typed errors (core/errors.py); anything else that escapes is a bug.
`answer_every_request(node)` wraps each service callback of a built node so that such a bug is
logged with its traceback and answered as a failure: `success`/`accepted` false and the error in
`message`/`reason` (whichever fields the response type has). Applied to every node spun by
`runtime.spin_nodes`; services created later are not wrapped.
"""

from __future__ import annotations

import inspect
import traceback
from collections.abc import Callable
from typing import Any

_FLAG_FIELDS = ("success", "accepted")
_TEXT_FIELDS = ("message", "reason")


def failure_response(response: Any, text: str) -> Any:
    """`response` marked as failed with `text`, in whichever of the usual fields it has."""
    fields = response.get_fields_and_field_types()
    for name in _FLAG_FIELDS:
        if fields.get(name) == "boolean":
            setattr(response, name, False)
    for name in _TEXT_FIELDS:
        if fields.get(name) == "string":
            setattr(response, name, text)
    result = getattr(response, "result", None)  # RunSkill: the reason travels in the result
    if result is not None and hasattr(result, "get_fields_and_field_types"):
        failure_response(result, text)
        if result.get_fields_and_field_types().get("outcome") == "string":
            result.outcome = "rejected"
    return response


def _guarded(callback: Callable, name: str, logger: Any) -> Callable:
    def answer(request: Any, response: Any) -> Any:
        try:
            return callback(request, response)
        except Exception as exc:  # a bug: say so loudly, but answer the caller
            logger.error(f"service {name}: unexpected {type(exc).__name__} while handling a "
                         f"request (answered as a failure):\n{traceback.format_exc()}")
            return failure_response(response, f"internal error in {name}: "
                                              f"{type(exc).__name__}: {exc}")

    answer.guarded = True  # type: ignore[attr-defined]
    return answer


def answer_every_request(node: Any) -> int:
    """Wrap the node's (synchronous) service callbacks; the number wrapped."""
    wrapped = 0
    for service in node.services:
        callback = service.callback
        if getattr(callback, "guarded", False) or inspect.iscoroutinefunction(callback):
            continue
        service.callback = _guarded(callback, service.srv_name, node.get_logger())
        wrapped += 1
    return wrapped
