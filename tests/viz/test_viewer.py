"""The meshcat viewer, headless: its own loopback server, the scene and animation, the server's end."""

from __future__ import annotations

import base64
import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import umsgpack
from conftest import load_robot
from scipy.integrate import trapezoid

from pvfc.fields import JointCircleField
from pvfc.simulation import simulate
from pvfc.viz import Viewer, animate_run, compare_runs


def listening_addresses(port: int) -> list[str]:
    """Local addresses with a TCP socket listening on ``port`` (Linux /proc)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, port_hex = local.rsplit(":", 1)
            if state == "0A" and int(port_hex, 16) == port:
                found.append(address)
    return found


def wait_gone(pid: int, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        # a zombie child of this process still answers kill(0): reap it if it is ours
        try:
            if os.waitpid(pid, os.WNOHANG)[0] == pid:
                return True
        except ChildProcessError:
            pass
        time.sleep(0.05)
    return False


def scene_commands(html: str) -> list[dict]:
    """meshcat's drawing commands packed in a static page, decoded."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads Linux's socket table")
def test_server_listens_on_loopback_only_and_ends_on_close():
    viewer = Viewer()
    port = int(viewer.url.split(":")[2].split("/")[0])
    zmq_port = int(viewer._window.zmq_url.rsplit(":", 1)[1]) if viewer._window else None
    pid = viewer.server.pid
    assert viewer.url.startswith("http://127.0.0.1:")
    assert listening_addresses(port) == ["0100007F"]  # 127.0.0.1, and nothing else
    assert listening_addresses(zmq_port) == ["0100007F"]
    viewer.close()
    assert not viewer.running and wait_gone(pid)
    assert listening_addresses(port) == []
    viewer.close()  # idempotent


def test_server_ends_when_its_parent_is_terminated(tmp_path):
    """SIGTERM runs no atexit handler: the server's watch on its parent must end it."""
    script = textwrap.dedent(
        """
        import sys, time
        from pvfc.viz import Viewer
        viewer = Viewer()
        print(viewer.server.pid, flush=True)
        time.sleep(60)
        """
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    server_pid = int(parent.stdout.readline())
    os.kill(server_pid, 0)  # running
    parent.send_signal(signal.SIGTERM)
    parent.wait(timeout=10)
    parent.stdout.close()
    assert wait_gone(server_pid, timeout=5.0)


def test_context_manager_ends_the_server():
    with Viewer() as viewer:
        pid = viewer.server.pid
        assert viewer.running
    assert wait_gone(pid)


@pytest.fixture(scope="module")
def scara_runs():
    from pvfc.experiments import section_vi as section6

    robot = load_robot("scara")
    pvfc_controller = section6.pvfc_controller(robot, 2.0, "exact")
    flywheel = 2.0 * pvfc_controller.flywheel_velocity_on_field(np.array(section6.START))
    pvfc_run = section6.run(
        pvfc_controller,
        section6.make_plant(robot, "exact"),
        duration=2.0,
        flywheel_velocity=flywheel,
        progress=False,
    )
    dccl_run = section6.run(
        section6.dccl(robot, 2.0, "exact"), section6.make_plant(robot, "exact"), duration=2.0, progress=False
    )
    return robot, pvfc_controller.field, pvfc_run, dccl_run


def test_compare_runs_builds_two_labelled_arms_contour_traces_flywheel_and_animation(scara_runs, tmp_path):
    robot, contour, pvfc_run, dccl_run = scara_runs
    with compare_runs(robot, {"PVFC": pvfc_run, "DCCL": dccl_run}, contour=contour) as viewer:
        pid = viewer.server.pid
        page = viewer.save_html(tmp_path / "compare.html")
    assert wait_gone(pid)
    commands = scene_commands(page.read_text())
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    for name in ("PVFC", "DCCL"):
        assert {f"/meshcat/{name}/visuals/link1_0", f"/meshcat/{name}/visuals/link2_0"} <= objects
        assert {
            f"/meshcat/labels/{name}",
            f"/meshcat/paths/{name}_traced",
            f"/meshcat/paths/{name}_contour",
        } <= objects
    assert (
        "/meshcat/flywheels/PVFC/disc" in objects and "/meshcat/flywheels/DCCL/disc" not in objects
    )  # DCCL has none
    # the two arms stand apart
    roots = {
        c["path"]: np.array(c["matrix"]).reshape(4, 4, order="F")
        for c in commands
        if c["type"] == "set_transform"
    }
    assert roots["/meshcat/PVFC"][0, 3] < roots["/meshcat/DCCL"][0, 3]
    # one animation: every link of both arms and the flywheel, one key per frame at 30 fps
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    tracks = {a["path"]: a["clip"] for a in animation["animations"]}
    assert "/meshcat/PVFC/visuals/link2_0" in tracks and "/meshcat/DCCL/visuals/link2_0" in tracks
    frames = 1 + int(round(2.0 * 30))
    for clip in tracks.values():
        assert clip["fps"] == 30
        assert all(len(track["keys"]) == frames for track in clip["tracks"])
    # the flywheel disc turns by ∫ẋ_F dt: its last quaternion is a rotation by that angle about z
    flywheel = {t["name"]: t["keys"] for t in tracks["/meshcat/flywheels/PVFC"]["tracks"]}
    x, y, z, w = flywheel[".quaternion"][-1]["value"]
    angle = trapezoid(pvfc_run.flywheel_velocity, pvfc_run.t)
    assert abs(x) < 1e-12 and abs(y) < 1e-12
    assert math.cos(0.5 * angle) * w + math.sin(0.5 * angle) * z == pytest.approx(1.0, abs=1e-6)
    # link 1 follows q1: its animated rotation at the last frame is q1(T) about z
    x, y, z, w = {t["name"]: t["keys"] for t in tracks["/meshcat/PVFC/visuals/link1_0"]["tracks"]}[
        ".quaternion"
    ][-1]["value"]
    q1 = pvfc_run.q[-1, 0]
    assert abs(math.cos(0.5 * q1) * w + math.sin(0.5 * q1) * z) == pytest.approx(1.0, abs=1e-6)


def test_panda_animation_resolves_its_meshes(tmp_path):
    robot = load_robot("panda")
    field = JointCircleField(
        dimension=7, joints=(1, 3), centre=(0.0, -1.5), radius=0.3, rest=[0.0, 0.0, 1.5, 0.7, 0.0]
    )
    import pvfc

    controller = pvfc.PVFC(robot, field, energy=20.0, gamma=0.5)
    run = simulate(
        controller,
        [0.0, 0.3, 0.0, -1.5, 0.0, 1.5, 0.7],
        np.zeros(7),
        1.0,
        flywheel_velocity=1.0,
        progress=False,
    )
    with animate_run(robot, run, name="panda", frame="panda_hand") as viewer:
        page = viewer.save_html(tmp_path / "panda.html")
    commands = scene_commands(page.read_text())
    meshes = [
        c for c in commands if c["type"] == "set_object" and c["path"].startswith("/meshcat/panda/visuals/")
    ]
    assert len(meshes) == robot.visual_model().ngeoms == 11  # link0–7, hand, two (locked) fingers
    # the mesh files' contents are embedded (Collada as the file's text): the page needs no server
    assert all(c["object"]["geometries"] or c["object"]["object"].get("data") for c in meshes)
    assert page.stat().st_size > 1_000_000


def test_no_server_is_left_running():
    from pvfc.viz import viewer as viewer_module

    assert len(viewer_module._OPEN) == 0
    mine = str(os.getpid())
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            cmdline = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"pvfc.viz.meshcat_server" in cmdline:
            assert mine.encode() not in cmdline, f"server {proc.name} of this test process still running"
