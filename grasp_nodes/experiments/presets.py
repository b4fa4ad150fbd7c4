"""`grasp reproduce NAME`: the thesis' basin/force experiments as sweep presets + a report.

Each preset is one or more sweep conditions (skill, hand, object, grid) run with
grasp_nodes.experiments.sweep, a side-by-side basin figure, and DIR/report.md with the measured
numbers beside the thesis' published ones and a paragraph, generated from the numbers, on where
they differ. The protocols (grid, spacing, rounds, seeds) are fixed from the thesis, each with
the sentence it comes from (`Preset.source`) and what had to be derived (`Preset.derived`);
see "protocols" below. ``--quick`` uses a coarse grid so a test finishes in seconds to minutes
(its ranges are then only as fine as its step). `grasp reproduce all` runs every preset and
writes REPORT.md (grasp_nodes.experiments.report).

Ranges are compared as [lo, hi] offsets in metres. §2.4 swept only +x and assumed symmetry, so
the ch. 2 presets sweep x >= 0 and report the x range as ± the largest successful |x|.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import sys
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from grasp_nodes.core import variation_budget as vb
from grasp_nodes.core.config_files import CONFIG_DIR
from grasp_nodes.core.errors import ConfigError
from grasp_nodes.core.hand_description import load_hand_description
from grasp_nodes.core.stats import wilson_interval
from grasp_nodes.experiments.cells import cells_of
from grasp_nodes.experiments.grid import parse_grid
from grasp_nodes.experiments.sweep import (
    START_METHODS,
    SweepError,
    SweepSpec,
    load_results,
    run_sweep,
    write_atomic,
)


@dataclass(frozen=True)
class Condition:
    """One sweep of a preset. Grid strings as on the CLI (mm, deg)."""

    label: str
    skill: str
    hand: str
    object_spec: str
    grid: tuple[str, str | None, str | None]
    quick_grid: tuple[str, str | None, str | None]
    seeds: int = 1
    quick_seeds: int = 1
    params: dict = field(default_factory=dict)
    # thesis figures: {"x": (lo, hi) m, "y": (lo, hi) m, "force": (lo, hi) N, "yaw_ok": n, ...}
    thesis: dict = field(default_factory=dict)
    mirror_x: bool = False  # x swept on one side only (§2.4 symmetry assumption)
    # what the thesis says bounds each edge ("x_hi", "y_lo", "y_hi"), quoted in the report when
    # the simulated edge differs from the thesis' by more than one grid step
    why: dict = field(default_factory=dict)
    # where the object stands: None = the trial protocol's default for the hand, "fixed" = the
    # F/T mount (§2.4; §5.4.4 "mounted on a force-torque sensor"), "free" = on the table
    mount: str | None = None


@dataclass(frozen=True)
class Preset:
    name: str
    section: str
    title: str
    conditions: tuple[Condition, ...]
    claim: str  # the thesis' qualitative finding, quoted or paraphrased with its section
    compare: str = "ranges"  # "ranges" | "yaw" | "area_order" | "force_order" | "wrench"
    protocol_note: str = ""  # a known difference between the simulated and the thesis protocol
    # the thesis' published numbers, quoted verbatim (REPORT.md prints them beside ours)
    quote: str = ""
    # the sentence(s) the protocol (grid, spacing, rounds) comes from, quoted verbatim
    source: str = ""
    # what the text does not give and how it was derived, and from what
    derived: str = ""
    # the thesis' direction of effect: (better, worse, metric) with metric "success" (higher
    # success rate), "primary_success" (the same without edge pinches, cells_of) or "force"
    # (lower disturbance force); tested pair by pair in REPORT.md
    direction: tuple[tuple[str, str, str], ...] = ()
    # the trial field a force is measured by (the "force" directions, the force medians and the
    # force plot): max_planar_force_n (the whole skill, lift included) or
    # max_planar_force_before_lift_n (§5.4.4 "during this process": the close; experiments/
    # phase_force.py). The report shows the whole-skill maximum beside a different measure.
    force_measure: str = "max_planar_force_n"


# ----------------------------------------------------------------------------- protocols
#
# Fixed in advance from the thesis (issue #13 part 1); test_presets.test_protocols_are_the_
# thesis' asserts every number below against the thesis text, so a grid cannot be moved to
# make a result appear. Where the thesis gives a region but not the grid's extent, the grid is
# the published region grown by EDGE_MARGIN_MM plus one grid step on every side, rounded out to
# the step: an edge within the issue's +-20 mm tolerance of the thesis' edge is then inside
# the grid with a cell beyond it, so "within 20 mm" or "wider by more" can be decided (a basin
# that still reaches the grid's edge is reported as "at least").
EDGE_MARGIN_MM = 20.0
MIN_SEEDS = 3  # cells the thesis ran once get at least 3 seeds (issue #13)


def grid_edge(extent_mm: float, step_mm: float) -> int:
    """|extent| + EDGE_MARGIN_MM + one step, rounded up to a whole number of steps (mm)."""
    return int(math.ceil((abs(extent_mm) + EDGE_MARGIN_MM + step_mm) / step_mm - 1e-9)
               * step_mm)


def ch2_grid(x_mm: float, y_mm: tuple[float, float], step_mm: float) -> tuple[str, str, None]:
    """§2.4: x >= 0 only (symmetry assumed), y both signs, around the region (x_mm, y_mm)."""
    return (f"0:{grid_edge(x_mm, step_mm)}:{step_mm:g}",
            f"{-grid_edge(y_mm[0], step_mm)}:{grid_edge(y_mm[1], step_mm)}:{step_mm:g}", None)


FF_WHY = {"x_hi": "§2.6: the feed-forward region is bounded on the side by the object slipping "
                  "out when only the outer links contact it",
          "y_hi": "§2.6: bounded on the top by the same outer-link slip",
          "y_lo": "§2.6: bounded on the bottom by the hand pushing the object out of its mount"}
RE_WHY = {"x_hi": "§2.6: the reactive region is limited on the side by the grasper's 100 mm "
                  "width (with some oblique-approach successes beyond it)",
          "y_hi": "§2.6: the upper edge is only limited by the arm's reach",
          "y_lo": "§2.6: the lower edge is limited by poor piezo readings at contact"}
IHY_NOTE = ("the i-HY offsets are world x/y from the pre-grasp pose over the object "
            "(grasp_nodes/experiments/trial.py); the thesis does not say how its offsets were "
            "applied on the Baxter, whose own error was several cm (§5.4.1)")
# the reactive approach's search range bounds the block's lower y edge on the line x = 0: at
# y -160 mm the hand ends its approach without touching the block (ground truth: no
# hand-object force in the trial, session 14 trace), i.e. not the piezo miss §2.6 names;
# test_presets holds the 150 mm to the skill's default
REACTIVE_REACH = ("the reactive approach gives up `overshoot_m` = 150 mm past the target "
                  "(assumed; the thesis approaches \"until contact occurs\" with no stated "
                  "limit), so where the object lies farther than that (the block at x = 0, "
                  "y <= -160 mm) the trial ends 'approach found no contact' with the hand never "
                  "having touched it")
# ch5-tape: the close with geometry_rules 0, the §5.4.3 text as written
TAPE_AS_WRITTEN = "compliant contact-relative as written"
POWER_GRASP = {"preshape": 0.0}  # §5.4.2 "open-loop power grasps" (ihy_common.PRESHAPE_NAMES)
CH2_QUICK = ("0:120:60", "-40:40:40", None)
# §2.6's regions (m); the figure's two plots share axes, so both conditions of one object are
# swept over the union of its two published regions (x: the larger, y: the wider)
CYL_FF, CYL_RE = {"x": (-0.080, 0.080), "y": (-0.030, 0.050)}, {"x": (-0.120, 0.120),
                                                                 "y": (-0.050, 0.050)}
BLK_FF, BLK_RE = {"x": (-0.090, 0.090), "y": (-0.030, 0.040)}, {"x": (-0.120, 0.120),
                                                                 "y": (-0.160, 0.060)}


def _union_mm(a: dict, b: dict) -> tuple[float, tuple[float, float]]:
    return (1e3 * max(a["x"][1], b["x"][1]),
            (1e3 * min(a["y"][0], b["y"][0]), 1e3 * max(a["y"][1], b["y"][1])))


CH2_SOURCE = ("§2.4: \"the robot was positioned at 10mm increments from the zero position in "
              "the positive x (symmetry in the positive and negative x direction was assumed) "
              "and positive nd negative y directions (grasping behavior is not symmetric in "
              "y). Forces on the object and whether the grasp was successful were recorded for "
              "each of these positions.\" §2.5: \"due to the large successful grasp range for "
              "the reactive algorithm with the rectangular object, positions were sampled at "
              "increments of 20mm, but were sampled at every 10mm for the other three cases.\"")
CH2_DERIVED = ("The text gives the spacing, not the grid's extent (Figs. 2.6/2.7 are not in the "
               "text): the grid is the union of the two published §2.6 regions of the object, "
               f"grown by {EDGE_MARGIN_MM:.0f} mm plus one step on each side (x from 0). Each "
               "position was recorded once in the thesis; here 3 seeds per cell.")
PRESETS: dict[str, Preset] = {p.name: p for p in (
    Preset("ch2-cylinder", "§2.4-2.6, Fig. 2.6", "SDM hand on the 48 mm PVC tube", (
        Condition("feed-forward", "feed_forward_grasp", "sdm", "pvc_tube",
                  ch2_grid(*_union_mm(CYL_FF, CYL_RE), 10), CH2_QUICK, seeds=MIN_SEEDS,
                  thesis=CYL_FF, mirror_x=True, why=FF_WHY),
        Condition("reactive", "reactive_align_grasp", "sdm", "pvc_tube",
                  ch2_grid(*_union_mm(CYL_FF, CYL_RE), 10), CH2_QUICK, seeds=MIN_SEEDS,
                  thesis={**CYL_RE, "force": (3.0, 5.0)}, mirror_x=True, why=RE_WHY)),
        "§2.6: the reactive algorithm enlarges the basin and limits forces to 3-5 N",
        quote="§2.6: \"the grasp space for the cylindrical object has been increased from "
              "approximately ±80mm in x and -30mm to +50mm in y to ±120mm in x and ±50mm in y\"; "
              "\"unbalanced contact forces on the objects were limited to between 3-5 N for all "
              "successful grasp locations for the reactive control algorithm, whereas large "
              "regions of greater than double those values were observed under the feed "
              "forward control method.\"",
        source=CH2_SOURCE, derived=CH2_DERIVED,
        direction=(("reactive", "feed-forward", "success"),)),
    Preset("ch2-block", "§2.4-2.6, Fig. 2.7", "SDM hand on the 38 x 89 mm wood block", (
        Condition("feed-forward", "feed_forward_grasp", "sdm", "wood_block",
                  ch2_grid(*_union_mm(BLK_FF, BLK_RE), 10), CH2_QUICK, seeds=MIN_SEEDS,
                  thesis=BLK_FF, mirror_x=True, why=FF_WHY),
        Condition("reactive", "reactive_align_grasp", "sdm", "wood_block",
                  ch2_grid(*_union_mm(BLK_FF, BLK_RE), 20), ("0:120:60", "-100:50:50", None),
                  seeds=MIN_SEEDS, thesis={**BLK_RE, "force": (3.0, 5.0)}, mirror_x=True,
                  why={**RE_WHY, "y_lo": "§2.6: the block's stronger edge contact gives the "
                       "piezo a clear signal, hence the long lower edge"})),
        "§2.6: reactive control enlarges the block's basin to -160...+60 mm in y",
        quote="§2.6: \"For the rectangular object, the grasp space was increased from "
              "approximately ±90mm in x and -30 to +40mm in y to ±120mm in x and -160mm to "
              "+60mm in y.\"; \"unbalanced contact forces on the objects were limited to "
              "between 3-5 N for all successful grasp locations for the reactive control "
              "algorithm\" (both objects).",
        source=CH2_SOURCE, derived=CH2_DERIVED + " The reactive condition at 20 mm (§2.5).",
        direction=(("reactive", "feed-forward", "success"),), protocol_note=REACTIVE_REACH),
    Preset("ch5-bottle", "§5.4.2, Fig. 5.7", "i-HY power grasp of the 1.5 kg water bottle", (
        Condition("stiff", "open_loop_close", "ihy_stiff", "water_bottle",
                  ("0", None, "-180:150:30"), ("0", None, "-60:60:60"), seeds=3,
                  params=POWER_GRASP, thesis={"yaw": (-math.radians(30), math.radians(30))}),
        Condition("compliant", "open_loop_close", "ihy", "water_bottle",
                  ("0", None, "-180:150:30"), ("0", None, "-60:60:60"), seeds=3,
                  params=POWER_GRASP, thesis={"yaw_fail": 1})),
        "§5.4.2: stiff fingers handle only ±30°, compliant ones all orientations but one",
        compare="yaw", protocol_note=IHY_NOTE,
        quote="§5.4.2: \"In the control case with stiff fingers, the grasp was able to handle "
              "only ±30° of orientation error, wheras with compliance the grasp was able to "
              "handle all orientations except for one that placed the thumb directly over the "
              "bottle neck\"",
        source="§5.4.2: \"the hand was rotated in 30 degrees increments around the vertical "
               "axis and 3 rounds of open-loop power grasps were executed using both the "
               "compliant fingers with flexure joints, and stiff fingers\"",
        derived="12 orientations (360°/30°) x 3 rounds (3 seeds) at the nominal position; the "
                "text gives no position offset.",
        direction=(("compliant", "stiff", "success"),)),
    Preset("ch5-tape", "§5.4.3, Fig. 5.8", "i-HY fingertip grasp of the tape roll", (
        Condition("stiff open-loop", "open_loop_close", "ihy_stiff", "tape_roll",
                  ("-80:80:20", "-80:80:20", None), ("-40:40:40", "0", None), seeds=MIN_SEEDS),
        Condition("compliant open-loop", "open_loop_close", "ihy", "tape_roll",
                  ("-80:80:20", "-80:80:20", None), ("-40:40:40", "0", None), seeds=MIN_SEEDS),
        Condition("compliant contact-relative", "contact_relative_close", "ihy", "tape_roll",
                  ("-80:80:20", "-80:80:20", None), ("-40:40:40", "0", None),
                  seeds=MIN_SEEDS),
        # the §5.4.3 controller as written, without the stopping rules and the pull the
        # skill gained for its object class (sessions 6-8); added in session 14 with its
        # protocol (this grid, these seeds, the directions below) before it ran
        Condition(TAPE_AS_WRITTEN, "contact_relative_close", "ihy", "tape_roll",
                  ("-80:80:20", "-80:80:20", None), ("-40:40:40", "0", None),
                  seeds=MIN_SEEDS, params={"geometry_rules": 0.0})),
        "§5.4.3: contact-relative control admits the largest offsets, compliance alone the "
        "smallest (stiff open-loop in between)", compare="area_order", protocol_note=IHY_NOTE,
        quote="§5.4.3: \"The admissible offset in the primary grasp was larger than both open "
              "loop cases because the fingers stopped against the object rather than pushing it "
              "way.\"; \"The first experimental group shows that compliance alone was unable to "
              "compensate for positioning errors.\" (Fig. 5.8: no number in the text)",
        source="§5.4.3: \"systematically offsetting the hand position from the actual object "
               "location in 2cm increments in both x and y direction until the edges of the "
               "graspable region were discovered\"",
        derived="\"Until the edges were discovered\" is adaptive; fixed in advance here as "
                "±80 mm in x and y at 20 mm (the preset's grid since session 1, set before any "
                "tape result), and REPORT.md says whether a success lies on the grid's outer "
                "ring (edge not discovered). Each offset ran once in the thesis; here 3 seeds.",
        # the thesis compares the controllers on "the primary grasp" (edge pinches apart,
        # sim_bridge.judge); total success kept beside it (session 9, docs/parameters.md)
        direction=(("compliant contact-relative", "stiff open-loop", "primary_success"),
                   ("compliant contact-relative", "compliant open-loop", "primary_success"),
                   ("compliant contact-relative", "stiff open-loop", "success"),
                   ("stiff open-loop", "compliant open-loop", "success"),
                   (TAPE_AS_WRITTEN, "stiff open-loop", "primary_success"),
                   (TAPE_AS_WRITTEN, "compliant open-loop", "primary_success"))),
    Preset("ch5-forces", "§5.4.4, Fig. 5.10", "disturbance force on the 107 mm cylinder", (
        Condition("PD servo", "open_loop_close", "ihy", "cylinder_107",
                  ("-40:40:10", None, None), ("-20:20:20", None, None), seeds=MIN_SEEDS,
                  mount="fixed"),
        Condition("tactile force control", "tactile_force_close", "ihy", "cylinder_107",
                  ("-40:40:10", None, None), ("-20:20:20", None, None), seeds=MIN_SEEDS,
                  mount="fixed"),
        Condition("contact-relative", "contact_relative_close", "ihy", "cylinder_107",
                  ("-40:40:10", None, None), ("-20:20:20", None, None), seeds=MIN_SEEDS,
                  mount="fixed")),
        "§5.4.4: force control and contact-relative control both cut the disturbance force of "
        "the open-loop grasp; contact-relative exerts the smallest", compare="force_order",
        protocol_note=IHY_NOTE + "; here the cylinder stands in the §2.4 F/T mount (0.1 N, "
        "1 kHz, 20-sample median) and the force is the largest planar mount force before the "
        "lift (§5.4.4: \"the disturbance forces measured during this process\", the close; "
        "the lift pulls on the mounted cylinder too); the whole-trial maximum is shown beside it",
        quote="§5.4.4: \"comparing to open-loop power grasps, both closed-loop force control "
              "and contact-referenced control significantly reduce the disturbance force "
              "applied to the object. However, contact-referenced control exerts an even "
              "smaller force than force feedback control strategy as shown in Fig. 5.10.\"",
        source="§5.4.4: \"The hand was mounted on a linear stage and and commanded to close on "
               "a cylinder (diameter 107mm) mounted on a force-torque sensor.\" Fig. 5.10: "
               "\"A large cylinder was mounted on a force-torque sensor and grasped under a "
               "range of offsets to compare different controllers.\"",
        derived="A linear stage: offsets along one axis (x). The range and spacing are not in "
                "the text: ±40 mm at 10 mm (§2.4's spacing; the preset's grid since session 1, "
                "set before any force result). Runs per offset not given: 3 seeds.",
        direction=(("tactile force control", "PD servo", "force"),
                   ("contact-relative", "PD servo", "force"),
                   ("contact-relative", "tactile force control", "force")),
        force_measure="max_planar_force_before_lift_n"),
    Preset("ch6-wrench", "§6.3.1, Fig. 6.9", "surface grasp on the allen wrench", (
        Condition("surface grasp", "surface_grasp", "ihy", "allen_wrench",
                  (f"{-grid_edge(65, 10)}:{grid_edge(65, 10)}:10", None, None),
                  ("-80:80:40", None, None), seeds=2,
                  thesis={"x": (-0.050, 0.050), "x_computed": (-0.065, 0.065)}),),
        "§6.3.1: computed permissible x-offset ±65 mm, measured ±50 mm", compare="wrench",
        protocol_note=IHY_NOTE,
        quote="§6.3.1: \"According to calculations, the permissible x-offset is ±65mm and the "
              "experimental results closely match this at ±50mm as shown in Fig. 6.9.\"",
        source="Fig. 6.9: \"An object was placed under a range of positioning offsets to "
               "demonstrate the accuracy of the basin of attraction calculations. Grasp success "
               "(out of two trials) is plotted vs. object displacement.\"",
        derived=f"2 trials per offset (Fig. 6.9), x only (\"x-offset\"). Range and spacing "
                f"are not in the text: the computed ±65 mm grown by {EDGE_MARGIN_MM:.0f} mm "
                "plus one step, at 10 mm (§2.4's spacing)."),
)}


def get_preset(name: str) -> Preset:
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; presets: {', '.join(sorted(PRESETS))}")
    return PRESETS[name]


def condition_spec(c: Condition, quick: bool) -> SweepSpec:
    from grasp_nodes.experiments.trial import default_mount  # trial machinery: ~1.5 s of import

    x, y, yaw = c.quick_grid if quick else c.grid
    mount = None if c.mount is None or c.mount == default_mount(c.hand) else c.mount
    return SweepSpec(c.skill, c.object_spec, parse_grid(x, y, yaw), c.hand,
                     c.quick_seeds if quick else c.seeds, 0, dict(c.params), mount)


def _slug(label: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in label).strip("_")


# ----------------------------------------------------------------------------- geometry / model


def wrench_basin_bound(object_length_m: float, finger_width_m: float) -> float:
    """§6.3.1 surface grasp, bound on the offset along the object's major axis: the hand is
    aligned to the major axis and its single thumb (centred, width w) must still land on the
    object, so |dx| <= L/2 + w/2. (The thesis gives the result, ±65 mm, not the calculation;
    this is our reading of it from the object and finger geometry.)"""
    return 0.5 * (vb._positive("L", object_length_m) + vb._positive("w", finger_width_m))


def _object_length(name: str) -> float:
    data = yaml.safe_load((CONFIG_DIR / "objects.yaml").read_text())["objects"][name]
    xs = []
    for part in data.get("parts", []):
        half = part.get("x", 2 * part.get("r", 0.0)) / 2
        xs += [part["pos"][0] - half, part["pos"][0] + half]
    return max(xs) - min(xs)


def _ihy_cfg() -> dict:
    return load_hand_description("ihy").data


def hand_mass_range(hand: str) -> dict:
    """Eq. 5.1-5.3 for a hand model: fingertip stiffness from config, §5.2's tolerances."""
    base = hand.removesuffix("_stiff")
    stiff = hand.endswith("_stiff")
    if base == "ihy":
        k = vb.ihy_fingertip_stiffness(_ihy_cfg(), stiff=stiff)
        k_tip, src = k["k_tip_n_per_m"], ("config/hands/ihy.yaml: servo-held tendon on the pin "
                                          "joint + distal flexure" + (" (locked)" if stiff else ""))
    elif base == "sdm":
        c = load_hand_description("sdm").mechanics
        lp, ld = c["proximal_length_m"] + c["distal_length_m"], c["distal_length_m"]
        k_tip = vb.fingertip_stiffness(
            (c["proximal_k_nm_per_rad"], math.inf if stiff else c["distal_k_nm_per_rad"]),
            (lp, ld))
        src = "config/hands/sdm.yaml: joint springs at constant tendon tension"
    else:
        raise ConfigError(f"no stiffness model for hand {hand!r} (sdm, ihy, ihy_stiff)")
    return {"hand": hand, "k_tip_n_per_m": k_tip, "k_source": src,
            "cases": vb.thesis_mass_range(k_tip)}


def skill_default_hand(skill: str) -> str:
    try:
        from grasp_nodes.core.skills.base import get_skill_class  # skill registry: ~1.2 s of import

        return get_skill_class(skill).hands[0]
    except Exception:  # skill not registered in this build: the i-HY is the ch. 5/6 hand
        return "ihy"


# ----------------------------------------------------------------------------- report


def _mirrored(r, mirror: bool):
    if r is None or not mirror:
        return r
    reach = max(abs(r[0]), abs(r[1]))
    return [-reach, reach]


def _measured(summary: dict, c: Condition) -> dict:
    """The extents compared with the thesis' are the region's around the zero position ("the
    grasp space ... ±120mm in x", §2.6): a failed cell inside it does not cut them short. The
    runs along the lines through zero are kept beside them ("x_line", "y_line")."""
    return {"x": _mirrored(summary["x_region_m"], c.mirror_x), "y": summary["y_region_m"],
            "x_line": _mirrored(summary["x_range_m"], c.mirror_x),
            "y_line": summary["y_range_m"], "yaw_inside": summary["yaw_inside_rad"],
            "area": summary["basin_area_m2"], "success": summary["success_fraction"],
            "force": summary["max_force_n"]}


def _fmt_extent(m: dict, axis: str) -> str:
    """The region's extent, and the line through zero's run where a failed cell cuts it."""
    region, line = _fmt_range(m[axis]), _fmt_range(m[f"{axis}_line"])
    return region if region == line else f"{region} (line through 0: {line})"


def _fmt_range(r, unit="mm") -> str:
    if r is None:
        return "none"
    if unit == "deg":
        return f"{math.degrees(r[0]):+.0f}…{math.degrees(r[1]):+.0f}°"
    if abs(r[0] + r[1]) < 1e-9:
        return f"±{r[1] * 1e3:.0f} mm"
    return f"{r[0] * 1e3:+.0f}…{r[1] * 1e3:+.0f} mm"


def _grid_edge(spec: SweepSpec, axis: str, r, mirrored: bool) -> bool:
    """Does the run [lo, hi] (as swept, not mirrored) touch the end of the grid?"""
    vals = getattr(spec.grid, axis).values
    if r is None or len(vals) < 2:
        return False
    return math.isclose(r[1], vals[-1]) or (not mirrored and math.isclose(r[0], vals[0]))


def _range_sentence(label: str, axis: str, meas, thesis, spec: SweepSpec,
                    why: dict, summary: dict, mirrored: bool) -> str:
    step = getattr(spec.grid, axis).step * 1e3
    raw = summary[f"{axis}_region_m"]
    other = "y" if axis == "x" else "x"
    at = summary[f"{axis}_range_at"][f"{other}_m"]
    if abs(at) > 1e-9:  # the grid has no 0 on the other axis: say where the line was taken
        label = f"{label} (around {other} = {at * 1e3:+.0f} mm, the grid value nearest 0)"
    if meas is None:
        return (f"{label}: no success at the nominal offset, so no {axis} range at all "
                f"(thesis {_fmt_range(thesis)}).")
    d_lo, d_hi = (meas[0] - thesis[0]) * 1e3, (meas[1] - thesis[1]) * 1e3
    close = abs(d_lo) <= step and abs(d_hi) <= step
    diff = ("within one grid step" if close
            else f"lower edge {d_lo:+.0f} mm, upper {d_hi:+.0f} mm")
    tol = max(abs(d_lo), abs(d_hi)) <= EDGE_MARGIN_MM + 1e-6
    s = (f"{label}: {axis} range {_fmt_range(meas)} vs thesis {_fmt_range(thesis)} "
         f"({diff}, step {step:.0f} mm; "
         f"{'both edges within' if tol else 'an edge outside'} ±{EDGE_MARGIN_MM:.0f} mm)")
    line = _mirrored(summary[f"{axis}_range_m"], mirrored)
    if line != meas:  # a failed cell on the line through zero, inside the region
        s += (f"; the extent is the region's: the line {other} = {at * 1e3:+.0f} mm alone runs "
              f"{_fmt_range(line)}, cut by failed cells inside the region")
    if _grid_edge(spec, axis, raw, mirrored):
        s += "; the basin reaches the edge of the swept grid, so it is at least this large"
    s += "."
    for edge, d in (("lo", -d_lo), ("hi", d_hi)):
        key = f"{axis}_{edge}"
        if abs(d) > step and key in why:
            s += (f" The {'upper' if edge == 'hi' else 'lower'} edge is {abs(d):.0f} mm "
                  f"{'wider' if d > 0 else 'narrower'} than the thesis' ({why[key]}).")
    return s


def rate_text(k: int, n: int) -> str:
    """k/n as "k/n = p % [lo-hi %]" with the 95 % Wilson interval."""
    ci = wilson_interval(k, n)
    if ci is None:
        return "0 trials"
    return f"{k}/{n} = {k / n:.0%} [{ci[0]:.0%}-{ci[1]:.0%}]"


def _area_cm2(a) -> str:
    return "n/a" if a is None else f"{a * 1e4:.0f} cm²"


def _force_txt(f) -> str:
    return "n/a" if not f else f"{f['median']:.1f} (max {f['max']:.1f})"


def difference_sentences(preset: Preset, runs: list[tuple[Condition, SweepSpec, dict]],
                         ) -> list[str]:
    """Where the simulated numbers differ from the thesis', generated from the numbers: range
    edges against the published ones (with the thesis' reason for an edge that is off), the
    force band, the failures by outcome, and the preset's own comparison."""
    paragraphs = []
    for c, spec, res in runs:
        s = res["summary"]
        m = _measured(s, c)
        th = c.thesis
        for axis in ("x", "y"):
            if axis in th and getattr(spec.grid, axis).size > 1:
                paragraphs.append(_range_sentence(c.label, axis, m[axis], th[axis], spec,
                                                  c.why, s, c.mirror_x and axis == "x"))
        if "force" in th:
            f = m["force"]
            if f:
                lo, hi = th["force"]
                where = ("inside that band" if lo <= f["min"] and f["max"] <= hi else
                         "partly below it" if f["min"] < lo and f["max"] <= hi else
                         "partly above it" if f["min"] >= lo else "wider on both sides")
                paragraphs.append(
                    f"{c.label}: successful grasps exerted {f['min']:.1f}-{f['max']:.1f} N "
                    f"(median {f['median']:.1f} N) vs the thesis' {lo:.0f}-{hi:.0f} N: {where}.")
    for c, _, res in runs:  # how the failures failed: the judge's outcome per failed trial
        failed = [t for t in res["trials"] if not t["success"]]
        if failed:
            paragraphs.append(f"{c.label} failures by outcome: {_failures(failed)}.")
    return paragraphs + _preset_comparison(preset, runs)


def _failures(failed: list[dict], max_reasons: int = 3) -> str:
    """'missed 87 (approach found no contact 84; ...)': the reasons where an outcome has at
    most `max_reasons` distinct ones (a reason with a measured number in it varies by trial)."""
    by_outcome = Counter(t.get("outcome", "?") for t in failed)
    parts = []
    for outcome, n in by_outcome.most_common():
        reasons = Counter(t.get("reason", "") for t in failed if t.get("outcome", "?") == outcome)
        detail = "; ".join(f"{r or '?'} {k}" for r, k in reasons.most_common()) \
            if len(reasons) <= max_reasons else ""
        parts.append(f"{outcome} {n}" + (f" ({detail})" if detail else ""))
    return ", ".join(parts)


def build_report(preset: Preset, runs: list[tuple[Condition, SweepSpec, dict]], quick: bool,
                 figure: str) -> str:
    lines = [f"# {preset.name}: {preset.title} ({preset.section})", "",
             f"Thesis: {preset.claim}.", "",
             f"Grid: {'quick (coarse) grid' if quick else 'thesis grid'}; simulation "
             "(sim_bridge, pybullet), trial protocol of grasp_nodes/experiments/trial.py.", "",
             f"![basins]({figure})", "",
             "| condition | skill / hand | trials | success (95 % CI) | x range (sim) "
             "| x range (thesis) | y range (sim) | y range (thesis) | basin area "
             "| max force N, median (max) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c, spec, res in runs:
        s = res["summary"]
        m = _measured(s, c)
        th = c.thesis
        sim = {a: _fmt_extent(m, a) if getattr(spec.grid, a).size > 1 else "—"
               for a in ("x", "y")}
        lines.append(
            f"| {c.label} | {c.skill} / {c.hand} | {s['n_trials']} "
            f"| {rate_text(s['n_success'], s['n_trials'])}"
            f" | {sim['x']} | {_fmt_range(th['x']) if 'x' in th else '—'}"
            f" | {sim['y']} | {_fmt_range(th['y']) if 'y' in th else '—'}"
            f" | {_area_cm2(m['area'])} | {_force_txt(m['force'])} |")
    paragraphs = difference_sentences(preset, runs)
    lines += ["", "## Simulation vs thesis", ""]
    lines += [" ".join(paragraphs) if paragraphs else "No comparable numbers."]
    if preset.protocol_note:
        lines += ["", f"Protocol difference: {preset.protocol_note}."]
    lines += ["", "Why they can differ: the hand, arm and object parameters marked \"assumed\" in "
              "config/*.yaml are not from the thesis; the simulated contact is pybullet's rigid "
              "contact with a soft-pad spring, not urethane; the judge's success test (lift-out, "
              "3 s shake) follows §2.4/§5.4.3 but the real arm's inertia, backlash and "
              "perception are modelled, not measured."]
    if quick:
        lines += ["", "Quick grid: every range above is only resolved to the coarse step; "
                  "run without --quick for the thesis grid."]
    return "\n".join(lines) + "\n"


def _preset_comparison(preset: Preset, runs) -> list[str]:
    out = []
    forces = {c.label: (res["summary"]["max_force_n"] or {}).get("max") for c, _, res in runs}
    if forces.get("feed-forward") and forces.get("reactive"):
        ratio = forces["feed-forward"] / forces["reactive"]
        out.append(f"Largest force: feed-forward {forces['feed-forward']:.1f} N vs reactive "
                   f"{forces['reactive']:.1f} N ({ratio:.1f}x); the thesis saw feed-forward "
                   "regions of more than double the reactive 3-5 N (§2.6): "
                   f"{'consistent' if ratio > 2 else 'not reproduced'}.")
    if preset.compare == "yaw":
        for c, spec, res in runs:
            s = res["summary"]
            n_yaw = spec.grid.yaw.size
            ok = s["yaw_inside_rad"]
            txt = f"{c.label}: {len(ok)} of {n_yaw} orientations succeed " \
                  f"({', '.join(f'{math.degrees(v):.0f}°' for v in ok) or 'none'})"
            if "yaw" in c.thesis:
                lim = math.degrees(c.thesis["yaw"][1])
                wrapped = [min(abs(math.degrees(v)), 360 - abs(math.degrees(v))) for v in ok]
                beyond = [w for w in wrapped if w > lim + 1e-6]
                txt += (f"; thesis ±{lim:.0f}°: {len(beyond)} successes beyond it")
            if "yaw_fail" in c.thesis:
                txt += (f"; thesis: all but {c.thesis['yaw_fail']} of 12 succeed, here "
                        f"{n_yaw - len(ok)} of {n_yaw} fail")
            out.append(txt + ".")
    elif preset.compare == "area_order":
        areas = {c.label: (res["summary"]["basin_area_m2"] or 0.0,
                           res["summary"]["success_fraction"] or 0.0) for c, _, res in runs}
        expected = ["compliant contact-relative", "stiff open-loop", "compliant open-loop"]
        for first in ("compliant contact-relative", TAPE_AS_WRITTEN):
            if first not in areas:
                continue
            labels = [first, *expected[1:]]
            order = sorted((k for k in areas if k in labels), key=lambda k: areas[k],
                           reverse=True)
            text = order[0]
            for prev, cur in itertools.pairwise(order):
                text += f" {'=' if areas[prev] == areas[cur] else '>'} {cur}"
            tie = any(areas[a] == areas[b] for a, b in itertools.pairwise(order))
            same = order == labels and not tie
            out.append(f"Basin size order (area, then success fraction): {text}; the thesis "
                       f"order is {' > '.join(labels)}: {'same' if same else 'different'}.")
    elif preset.compare == "force_order":
        # §5.4.4 measures the disturbance force of every grasp of the mounted cylinder; a cell
        # (one offset, its seeds' median) is one measurement (experiments/cells.py)
        med = {c.label: _median_cell_force(res["trials"], preset.force_measure)
               for c, _, res in runs}
        known = {k: v for k, v in med.items() if v is not None}
        order = sorted(known, key=known.get)
        expected = ["contact-relative", "tactile force control", "PD servo"]
        if not known:
            out.append(f"No trial recorded a {measure_text(preset.force_measure)} (the object "
                       "not on the F/T mount, or trials recorded before the measure existed), "
                       "so the §5.4.4 force comparison (thesis: "
                       f"{' < '.join(expected)}) cannot be made.")
        else:
            out.append(f"Median disturbance force ({measure_text(preset.force_measure)}) "
                       "over the offsets (each the median of its seeds): " + ", ".join(
                f"{k} {v:.2f} N" for k, v in known.items()) + "; lowest to highest: "
                f"{' < '.join(order)}; thesis: {' < '.join(expected)}: "
                f"{'same' if order == expected else 'different'}.")
    elif preset.compare == "wrench":
        c, spec, res = runs[0]
        bound = wrench_basin_bound(_object_length(c.object_spec),
                                   _ihy_cfg()["geometry"]["finger_width"])
        m = _measured(res["summary"], c)
        out.append(f"Geometric bound from the model (|dx| <= L/2 + w_thumb/2): ±{bound * 1e3:.1f} "
                   f"mm vs the thesis' computed ±65 mm; simulated range {_fmt_range(m['x'])} vs "
                   f"measured ±50 mm. "
                   + ("The simulated basin is inside the geometric bound, as in the thesis."
                      if m["x"] is not None and max(map(abs, m["x"])) <= bound + 1e-9 else
                      "The simulated basin is not inside the geometric bound."))
    return out


_MEASURE_TXT = {"max_planar_force_n": "largest planar mount force of the trial",
                "max_planar_force_before_lift_n": "largest planar mount force before the lift"}


def measure_text(key: str) -> str:
    """What a force measure (a trial field) is, in words."""
    return _MEASURE_TXT.get(key, key)


def _median_cell_force(trials: list[dict], key: str) -> float | None:
    forces = [c["force"] for c in cells_of(trials, key).values() if c["force"] is not None]
    return float(np.median(forces)) if forces else None


def sweep_conditions(name: str, out_dir: str | os.PathLike, trial_fn: str, seeds: int = 1,
                     workers: int = 1, start_method: str = "spawn") -> dict[str, list[dict]]:
    """Every condition of preset `name` on its full grid with `seeds` seeds, each trial run by
    `trial_fn` (a diagnostic's trial function, "module:function") into out_dir/<condition>
    (resumable, no plots, no report); the trials by condition label."""
    out, trials = Path(out_dir), {}
    for c in get_preset(name).conditions:
        spec = replace(condition_spec(c, quick=False), seeds=seeds, base_seed=0)
        run_sweep(spec, out / _slug(c.label), workers=workers, trial_fn=trial_fn,
                  progress=False, plot=False, start_method=start_method)
        trials[c.label] = load_results(out / _slug(c.label))["trials"]
    return trials


def diagnostic_cli(argv: list[str] | None, description: str, trial_fn: str,
                   summarize: Callable[[dict[str, list[dict]]], dict]) -> int:
    """The command line of a per-trial diagnostic over a preset (experiments.first_touch,
    link_forces): PRESET --out DIR [--workers N] [--start-method M]; the first seed of every
    cell of every condition (`sweep_conditions`: the preset's own repeat-0 trials), then
    `summarize(trials by condition)` into DIR/summary.json and printed."""
    import argparse

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("preset")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--start-method", default="forkserver", choices=START_METHODS)
    a = ap.parse_args(argv)
    try:
        trials = sweep_conditions(a.preset, a.out, trial_fn, seeds=1, workers=a.workers,
                                  start_method=a.start_method)
    except (ConfigError, SweepError) as exc:  # bad preset / trial function; trials raised
        print(f"error: {exc}", file=sys.stderr)
        return 2
    summary = summarize(trials)
    write_atomic(a.out / "summary.json", json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary.get("conditions", summary), indent=1))
    return 0


def reproduce(name: str, out_dir: str | os.PathLike, workers: int = 1, quick: bool = False,
              executor: str = "local", scheduler: str | None = None, trial_fn=None,
              progress: bool = True, start_method: str = "spawn") -> Path:
    """Run preset `name` into out_dir (resumable); returns the path of report.md."""
    preset = get_preset(name)
    specs = [(c, condition_spec(c, quick)) for c in preset.conditions]
    out = Path(out_dir)
    runs = []
    for c, spec in specs:
        sub = out / _slug(c.label)
        res = run_sweep(spec, sub, workers=workers, executor=executor, scheduler=scheduler,
                        trial_fn=trial_fn, progress=progress,
                        start_method=start_method).results
        runs.append((c, spec, load_results(sub) if res is None else res))
    # matplotlib only when a plot is asked (~2.5 s)
    from grasp_nodes.experiments.basin_plot import plot_comparison

    tmp = out / f".comparison.tmp{os.getpid()}.png"
    plot_comparison([r for _, _, r in runs], tmp, [c.label for c, _, _ in runs])
    os.replace(tmp, out / "comparison.png")
    summary = {c.label: {"dir": _slug(c.label), "summary": r["summary"]} for c, _, r in runs}
    write_atomic(out / "preset.json", json.dumps({"preset": name, "quick": quick,
                                                  "conditions": summary}, indent=1))
    write_atomic(out / "report.md", build_report(preset, runs, quick, "comparison.png"))
    return out / "report.md"

