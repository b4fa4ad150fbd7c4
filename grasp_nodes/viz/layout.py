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

A graph started with `namespace:=left` (docs/design.md "Names") has its topics under /left/
and its frames under left/: `python -m grasp_nodes.viz.layout FILE --namespace left` writes
the layout for it (the shipped file is the one without a namespace).
"""

from __future__ import annotations

import json
from pathlib import Path

import foxglove.layouts as fl

from grasp_nodes.core.ros_names import frame_prefix, in_namespace
from grasp_nodes.viz.unroll import plot_prefix

LAYOUT_FILE = Path(__file__).resolve().parents[2] / "config" / "foxglove_layout.json"
IHY_LINKS = ("f0_proximal", "f0_distal", "f1_proximal", "f1_distal", "f2_proximal",
             "f2_distal", "palm")
IHY_DISTAL_TAXELS = {f"f{k}_distal": tuple(f"f{k}_distal_{i}" for i in range(3))
                     for k in range(3)}
SDM_PADS = tuple(f"f{k}_{part}" for k in range(4) for part in ("proximal", "distal"))
JOINT_ANGLES = 6  # /hand/joint_angles positions plotted (i-HY: 3 fingers x 2 flexure joints)


def three_dee(ns: str = "") -> fl.ThreeDeePanel:
    markers = ("/contacts/markers", "/hand/taxels/markers", "/map/markers")
    topics = {in_namespace(t, ns): fl.BaseRendererRosMarkerTopicSettings(visible=True)
              for t in markers}
    topics[in_namespace("/camera/overhead/image_raw", ns)] = fl.BaseRendererImageTopicSettings(
        visible=True)
    world = frame_prefix(ns) + "world"
    return fl.ThreeDeePanel(title="hand, contacts, map", config=fl.ThreeDeeConfig(
        fixed_frame=world, follow_tf=world,
        camera_state=fl.ThreeDeeCameraState(distance=0.9, perspective=True, phi=55.0,
                                            target=(0.0, 0.0, 0.1), theta_offset=45.0),
        layers={"robot": fl.BaseRendererUrdfLayerSettings(
            visible=True, source_type="topic", topic=in_namespace("/robot_description", ns),
            **({"frame_prefix": frame_prefix(ns)} if ns else {}))},  # the TF frames' prefix
        topics=topics))


def _plot(title: str, series: list[tuple[str, str]], header_stamp: bool) -> fl.PlotPanel:
    method = "headerStamp" if header_stamp else "receiveTime"
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=path, label=label, enabled=True, timestamp_method=method)
               for path, label in series],
        show_legend=True, legend_display="floating"))


def plots(ns: str = "") -> list[fl.PlotPanel]:
    def unrolled(topic: str) -> str:
        return plot_prefix(in_namespace(topic, ns))

    taxels = [(f"{unrolled('/hand/taxels')}/{link}.{name}", name)
              for link, names in IHY_DISTAL_TAXELS.items() for name in names]
    piezo = [(f"{unrolled('/hand/piezo')}/{pad}.voltage", pad) for pad in SDM_PADS]
    force = [(f"{unrolled('/mount/wrench')}.force.{axis}", f"F{axis}") for axis in "xyz"]
    angles = [(f"{in_namespace('/hand/joint_angles', ns)}.position[{k}]", f"joint {k}")
              for k in range(JOINT_ANGLES)]
    return [_plot("i-HY distal taxels (Pa, per sample)", taxels, True),
            _plot("SDM piezo pads (V, per sample)", piezo, True),
            _plot("F/T mount force (N, per sample)", force, True),
            _plot("joint angles (rad, calibrated)", angles, True)]


def states(ns: str = "") -> fl.StateTransitionsPanel:
    contacts = in_namespace("/contacts", ns)
    series = [fl.StateTransitionsSeries(
        value=f'{contacts}.links[:]{{link_name=="{link}"}}.in_contact', label=link,
        enabled=True, timestamp_method="headerStamp") for link in IHY_LINKS]
    series.append(fl.StateTransitionsSeries(value=f"{in_namespace('/skills/state', ns)}.state",
                                            label="skill",
                                            enabled=True, timestamp_method="receiveTime"))
    return fl.StateTransitionsPanel(title="contacts and skill state",
                                    config=fl.StateTransitionsConfig(paths=series))


def build_layout(namespace: str = "") -> fl.Layout:
    """The layout of a graph in `namespace` ('' = none: the shipped file)."""
    ns = namespace
    image = fl.ImagePanel(title="overhead camera", config=fl.ImageConfig(
        image_mode=fl.ImageModeConfig(
            image_topic=in_namespace("/camera/overhead/image_raw", ns),
            calibration_topic=in_namespace("/camera/overhead/camera_info", ns))))
    skill = fl.RawMessagesPanel(title="skill state", config=fl.RawMessagesConfig(
        topic_path=in_namespace("/skills/state", ns)))
    p = plots(ns)
    left = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=3, content=three_dee(ns)),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction="row", items=[
            fl.SplitItem(content=image), fl.SplitItem(content=skill)]))])
    right = fl.SplitContainer(direction="column", items=[
        *(fl.SplitItem(content=panel) for panel in p),
        fl.SplitItem(proportion=1.5, content=states(ns))])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=left), fl.SplitItem(proportion=2, content=right)]))


def layout_json(namespace: str = "") -> str:
    return json.dumps(json.loads(build_layout(namespace).to_json()), indent=2) + "\n"


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="write the Foxglove layout")
    parser.add_argument("file", nargs="?", type=Path, default=LAYOUT_FILE)
    parser.add_argument("--namespace", default="", help="the graph's namespace:= ('' = none)")
    args = parser.parse_args()
    args.file.write_text(layout_json(args.namespace))
    print(f"wrote {args.file}")
