"""HandContactState (core/contact_fusion.py) -> grasp_interfaces/ContactState (+ LinkContact).

Sources set -> SOURCE_* bitmask, event None/"onset"/"removal" -> EVENT_NONE/ONSET/REMOVAL,
error_state "none"/"ambiguous"/"sensor_stale" -> ERROR_*. Unknown numbers stay NaN.

`LinkContact.location` is the contact point in the link's URDF frame (the TF frame of that
name, docs/design.md "Frames"), filled only when the location along the link is known: the
point `location_along_link` from the link frame's origin along the link's axis
(`core.urdf.link_axis`: +y along a finger, +x across the i-HY palm), on the link's sensing
surface (`core.contact_display.pad_surface`: an i-HY finger's taxel strip, half a finger
thickness towards the closing side) - where the markers draw it, and where the simulator's
taxel model measured it from (test_sim_frames: within a few mm of pybullet's contact point
through /tf). A 1-D taxel strip cannot tell where across its width (the joint axis) the
contact is: that coordinate is the strip's centre line.
"""

from __future__ import annotations

import functools
import math

from grasp_interfaces.msg import ContactState, LinkContact

from grasp_nodes.core.contact_display import pad_surface, point_on_link
from grasp_nodes.core.contact_fusion import HandContactState, LinkContactState
from grasp_nodes.core.contact_truth_table import Verdict
from grasp_nodes.core.hand_description import load_hand_description, split_hand_name
from grasp_nodes.core.hand_port import HandInfo
from grasp_nodes.ros_conversions import from_time, to_time

SOURCE_BITS = {
    "piezo": LinkContact.SOURCE_PIEZO,
    "tactile": LinkContact.SOURCE_TACTILE,
    "deflection": LinkContact.SOURCE_DEFLECTION,
}
EVENT_CODES = {None: LinkContact.EVENT_NONE, "onset": LinkContact.EVENT_ONSET,
               "removal": LinkContact.EVENT_REMOVAL}
ERROR_CODES = {"none": ContactState.ERROR_NONE, "ambiguous": ContactState.ERROR_AMBIGUOUS,
               "sensor_stale": ContactState.ERROR_SENSOR_STALE}


def source_mask(sources) -> int:
    """Bitmask of the SOURCE_* flags for a set of source names (unknown names are ignored)."""
    mask = 0
    for s in sources:
        mask |= SOURCE_BITS.get(s, 0)
    return mask


def sources_from_mask(mask: int) -> frozenset[str]:
    return frozenset(name for name, bit in SOURCE_BITS.items() if mask & bit)


@functools.lru_cache(maxsize=32)
def hand_model(hand_name: str) -> str:
    """The described model ('ihy', 'sdm', ...) of a hand name ('ihy_stiff' -> 'ihy'), whose
    link frames core.urdf builds; SpecError/ConfigError if the hand is not described."""
    return load_hand_description(split_hand_name(hand_name)[0]).model


def link_contact_msg(state: LinkContactState, hand: HandInfo) -> LinkContact:
    """One link's message; `hand` (the detector's) places the location in the link frame."""
    msg = LinkContact()
    msg.link_name = state.name
    msg.in_contact = bool(state.in_contact)
    msg.sources = source_mask(state.sources)
    msg.event = EVENT_CODES.get(state.event, LinkContact.EVENT_NONE)
    loc = float(state.location_along_link)
    msg.location_valid = math.isfinite(loc)
    msg.location_along_link = loc
    if msg.location_valid:
        model = hand_model(hand.name)
        msg.location.x, msg.location.y, msg.location.z = point_on_link(
            model, state.name, loc, pad_surface(model, state.name, hand))
    else:
        msg.location.x = msg.location.y = msg.location.z = math.nan
    msg.force_n = float(state.force_n)
    msg.piezo_snr = float(state.piezo_snr)
    msg.deflection_rad = float(state.deflection_rad)
    return msg


def contact_state_msg(state: HandContactState, hand: HandInfo,
                      extra_stale: tuple[str, ...] = (), frame_id: str = "palm") -> ContactState:
    """The message for one update of `hand`'s detector; `extra_stale` adds inputs the node
    itself found silent."""
    msg = ContactState()
    msg.header.stamp = to_time(state.t)
    msg.header.frame_id = frame_id
    msg.tick = int(state.tick)
    msg.links = [link_contact_msg(s, hand) for s in state.links.values()]
    stale = tuple(dict.fromkeys((*state.stale_inputs, *extra_stale)))
    error = state.error_state
    detail = state.error_detail
    if stale and error != "sensor_stale":
        error = "sensor_stale"
        extra = [s for s in stale if s not in state.stale_inputs]
        detail = "no messages on " + ", ".join(extra) + (f"; {detail}" if detail else "")
    msg.error_state = ERROR_CODES[error]
    msg.error_detail = detail
    msg.stale_inputs = list(stale)
    verdict_fields(msg, state.verdict)
    return msg


def verdict_fields(msg: ContactState, verdict) -> None:
    """Carry the §2.3 truth-table verdict closed in this update (if any) on the message."""
    if verdict is None:
        return
    msg.verdict_kind = verdict.kind
    msg.verdict_link = verdict.link or ""
    msg.verdict_pads = list(verdict.pads)
    msg.verdict_rule = verdict.rule
    msg.verdict_t_first = float(verdict.t_first)


def contact_state_from_msg(msg: ContactState, hand=None,
                           epoch_start_sec: int = 0) -> HandContactState:
    """ContactState -> HandContactState, so skills see over ROS what they see in-process
    (`t` in epoch time: the stamp less its epoch's start, ros_conversions.from_time)."""
    events = {v: k for k, v in EVENT_CODES.items()}
    errors = {v: k for k, v in ERROR_CODES.items()}
    links = {}
    for lk in msg.links:
        links[lk.link_name] = LinkContactState(
            name=lk.link_name, in_contact=bool(lk.in_contact),
            sources=sources_from_mask(lk.sources), event=events.get(lk.event),
            location_along_link=float(lk.location_along_link), force_n=float(lk.force_n),
            piezo_snr=float(lk.piezo_snr), deflection_rad=float(lk.deflection_rad))
    if hand is not None:  # links the detector did not report stay present, not in contact
        for link in hand.links:
            links.setdefault(link.name, LinkContactState(name=link.name))
    verdict = None
    if msg.verdict_kind:
        verdict = Verdict(msg.verdict_kind, msg.verdict_link or None, tuple(msg.verdict_pads),
                          msg.verdict_rule, float(msg.verdict_t_first))
    return HandContactState(tick=int(msg.tick), t=from_time(msg.header.stamp, epoch_start_sec),
                            links=links,
                            error_state=errors.get(msg.error_state, "none"),
                            error_detail=msg.error_detail,
                            stale_inputs=tuple(msg.stale_inputs), verdict=verdict)
