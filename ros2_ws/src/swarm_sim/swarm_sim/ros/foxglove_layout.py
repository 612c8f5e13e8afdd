"""The Foxglove layout of a run (``swarm view --write-layout``; the repository ships the one
for five robots in ``docs/foxglove/swarm-search.json``): the map, the robots, their scans and
/tf in a 3D panel, every robot's fusion over time, the search status, and the robots' nodes'
``/diagnostics`` (their levels, and one node's figures)."""

from __future__ import annotations

import json

from swarm_sim.topics import robot_ns

__all__ = ['layout_json', 'layout_topics']


def layout_topics(robots: int) -> list[str]:
    """Every topic the layout names (for checking it against what a run advertises); the 3D
    panel also draws the robots' frames, from /tf, which it takes by itself."""
    return ['/map', '/swarm/markers', '/swarm/status', '/diagnostics',
            *(f'{robot_ns(i)}/scan' for i in range(robots)),
            *(f'{robot_ns(i)}/fusion' for i in range(robots))]


def layout_json(robots: int) -> str:
    """The layout for a run of ``robots`` robots, as Foxglove imports it (JSON)."""
    import foxglove.layouts as fl

    scene = fl.ThreeDeePanel(title='map, robots, scans', config=fl.ThreeDeeConfig(
        follow_tf='map',
        topics={
            '/map': fl.BaseRendererRosOccupancyGridTopicSettings(visible=True, alpha=0.9),
            '/swarm/markers': fl.BaseRendererRosMarkerTopicSettings(visible=True),
            **{f'{robot_ns(i)}/scan': fl.BaseRendererLaserScanTopicSettings(visible=True)
               for i in range(robots)},
        },
        layers={'grid': fl.BaseRendererGridLayerSettings(visible=False)}))
    fusion = fl.PlotPanel(title='fusion (Eq. 16) per robot', config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f'{robot_ns(i)}/fusion.fusion', label=f'robot {i}',
                             enabled=True) for i in range(robots)],
        show_legend=True))
    status = fl.RawMessagesPanel(title='search status',
                                 config=fl.RawMessagesConfig(topic_path='/swarm/status'))
    # The nodes' /diagnostics (swarm_fusion.ros.diagnostics): stale after 3 periods of 1 s.
    summary = fl.DiagnosticsSummaryPanel(
        title="robots' nodes: diagnostics", config=fl.DiagnosticsSummaryConfig(
            topic_to_render='/diagnostics', sort_by_level=True, seconds_until_stale=3.0))
    detail = fl.DiagnosticsDetailPanel(
        title='diagnostics of robot_0/controller', config=fl.DiagnosticsDetailConfig(
            topic_to_render='/diagnostics', selected_hardware_id=robot_ns(0).strip('/'),
            selected_name=f"{robot_ns(0).strip('/')}/controller", seconds_until_stale=3.0))
    layout = fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=scene),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction='column', items=[
            fl.SplitItem(proportion=2, content=fusion),
            fl.SplitItem(proportion=1, content=status),
            fl.SplitItem(proportion=1, content=summary),
            fl.SplitItem(proportion=1, content=detail)])),
    ]))
    return json.dumps(json.loads(layout.to_json()), indent=1) + '\n'
