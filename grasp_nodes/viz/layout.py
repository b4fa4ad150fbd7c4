"""The shipped Foxglove layout (config/foxglove_layout.json), built with foxglove-sdk's layout
classes (`foxglove.layouts`: the SDK's own schema of Foxglove's panels, so the file stays
importable as the app evolves). `python -m grasp_nodes.viz.layout` rewrites the file;
test/viz/test_layout.py holds the two in step.

Panels (topics: docs/design.md "Topics"; plot topics: viz/unroll.py):
- 3D (fixed frame `world`): the hand on its arm from /robot_description driven by /tf and
  /tf_static, the contact markers (/contacts/markers), taxel loads (/hand/taxels/markers),
  the space-sweeping map (/map/markers) and the overhead camera image in its frame. The object
  itself is ground truth, which only the judge sees (docs/design.md "Ground truth"): it shows
  in the camera image and, as it is found, in the map.
- Image: /camera/overhead/image_raw.
- Plots, one sample per point from the unrolled plot topics, on each sample's header.stamp:
  the i-HY distal taxels (Pa), the SDM piezo pads (V), the F/T mount force (N);
  and the calibrated joint angles (/hand/joint_angles, one per tick).
- State transitions: each link's contact (/contacts in_contact by link name) and the
  running skill's state machine (/skills/state.state); Raw messages: /skills/state.
"""

from __future__ import annotations

import sys
from pathlib import Path

import foxglove.layouts as fl

from grasp_nodes.viz.unroll import plot_prefix

LAYOUT_FILE = Path(__file__).resolve().parents[2] / "config" / "foxglove_layout.json"
IHY_LINKS = ("f0_proximal", "f0_distal", "f1_proximal", "f1_distal", "f2_proximal",
             "f2_distal", "palm")
IHY_DISTAL_TAXELS = {f"f{k}_distal": tuple(f"f{k}_distal_{i}" for i in range(3))
                     for k in range(3)}
SDM_PADS = tuple(f"f{k}_{part}" for k in range(4) for part in ("proximal", "distal"))
JOINT_ANGLES = 6  # /hand/joint_angles positions plotted (i-HY: 3 fingers x 2 flexure joints)


def three_dee() -> fl.ThreeDeePanel:
    markers = ("/contacts/markers", "/hand/taxels/markers", "/map/markers")
    topics = {t: fl.BaseRendererRosMarkerTopicSettings(visible=True) for t in markers}
    topics["/camera/overhead/image_raw"] = fl.BaseRendererImageTopicSettings(visible=True)
    return fl.ThreeDeePanel(title="hand, contacts, map", config=fl.ThreeDeeConfig(
        fixed_frame="world", follow_tf="world",
        camera_state=fl.ThreeDeeCameraState(distance=0.9, perspective=True, phi=55.0,
                                            target=(0.0, 0.0, 0.1), theta_offset=45.0),
        layers={"robot": fl.BaseRendererUrdfLayerSettings(
            visible=True, source_type="topic", topic="/robot_description")},
        topics=topics))


def _plot(title: str, series: list[tuple[str, str]], header_stamp: bool) -> fl.PlotPanel:
    method = "headerStamp" if header_stamp else "receiveTime"
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=path, label=label, enabled=True, timestamp_method=method)
               for path, label in series],
        show_legend=True, legend_display="floating"))


def plots() -> list[fl.PlotPanel]:
    taxels = [(f"{plot_prefix('/hand/taxels')}/{link}.{name}", name)
              for link, names in IHY_DISTAL_TAXELS.items() for name in names]
    piezo = [(f"{plot_prefix('/hand/piezo')}/{pad}.voltage", pad) for pad in SDM_PADS]
    force = [(f"{plot_prefix('/mount/wrench')}.force.{axis}", f"F{axis}") for axis in "xyz"]
    angles = [(f"/hand/joint_angles.position[{k}]", f"joint {k}") for k in range(JOINT_ANGLES)]
    return [_plot("i-HY distal taxels (Pa, per sample)", taxels, True),
            _plot("SDM piezo pads (V, per sample)", piezo, True),
            _plot("F/T mount force (N, per sample)", force, True),
            _plot("joint angles (rad, calibrated)", angles, True)]


def states() -> fl.StateTransitionsPanel:
    series = [fl.StateTransitionsSeries(
        value=f'/contacts.links[:]{{link_name=="{link}"}}.in_contact', label=link,
        enabled=True, timestamp_method="headerStamp") for link in IHY_LINKS]
    series.append(fl.StateTransitionsSeries(value="/skills/state.state", label="skill",
                                            enabled=True, timestamp_method="receiveTime"))
    return fl.StateTransitionsPanel(title="contacts and skill state",
                                    config=fl.StateTransitionsConfig(paths=series))


def build_layout() -> fl.Layout:
    image = fl.ImagePanel(title="overhead camera", config=fl.ImageConfig(
        image_mode=fl.ImageModeConfig(image_topic="/camera/overhead/image_raw",
                                      calibration_topic="/camera/overhead/camera_info")))
    skill = fl.RawMessagesPanel(title="skill state", config=fl.RawMessagesConfig(
        topic_path="/skills/state"))
    p = plots()
    left = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=3, content=three_dee()),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction="row", items=[
            fl.SplitItem(content=image), fl.SplitItem(content=skill)]))])
    right = fl.SplitContainer(direction="column", items=[
        *(fl.SplitItem(content=panel) for panel in p),
        fl.SplitItem(proportion=1.5, content=states())])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=left), fl.SplitItem(proportion=2, content=right)]))


def layout_json() -> str:
    import json

    return json.dumps(json.loads(build_layout().to_json()), indent=2) + "\n"


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else LAYOUT_FILE
    target.write_text(layout_json())
    print(f"wrote {target}")
