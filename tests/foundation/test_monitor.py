"""The progress monitor (compose's viz profile) on the in-memory bus."""

import logging

from schemas import Diagnostics, MissionProgress, SimMetrics
from schemas.keys import DIAGNOSTICS, METRICS, PROGRESS
from sge.bus import MemoryHub
from sge.monitor import MonitorConfig, MonitorNode


def test_monitor_reports_presence_progress_metrics_and_new_drops(caplog):
    caplog.set_level(logging.INFO, logger="sge.monitor")
    hub = MemoryHub("robot")
    MonitorNode(hub.bus(), MonitorConfig(report_period_s=1.0))
    sim = hub.bus()
    sim.declare_alive("sim_bridge")
    sim.publish(PROGRESS, MissionProgress(state="exploring", waypoints=4, visited=1))
    sim.publish(METRICS, SimMetrics(world="campus", explored_volume=12.5, coverage=3.0, distance=7.0))
    sim.publish(DIAGNOSTICS, Diagnostics(service="sampler", counters={"dropped.decode.camera/rgb": 2}), service="sampler")
    sim.publish(DIAGNOSTICS, Diagnostics(service="sampler", counters={"dropped.decode.camera/rgb": 2}), service="sampler")
    hub.run(max_time=1.5)
    sim.close()
    text = caplog.text
    assert "sim_bridge up" in text and "sim_bridge gone" in text
    assert "mission exploring" in text
    assert "4 waypoints, 1 visited" in text
    assert "explored 12.5 m3" in text
    assert text.count("sampler has dropped 2 message(s)") == 1
