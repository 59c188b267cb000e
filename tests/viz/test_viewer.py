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
import types
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import trimesh
import umsgpack
from conftest import load_robot
from scipy.integrate import trapezoid

from pvfc.fields import JointCircleField
from pvfc.simulation import simulate
from pvfc.viz import Viewer, animate_run, compare_runs
from pvfc.viz.camera import MIN_ASPECT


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


def mesh_positions(data: dict) -> np.ndarray:
    """The vertex positions (k × 3) [m] of a page's BufferGeometry (float32, packed by meshcat)."""
    packed = data["attributes"]["position"]
    return np.frombuffer(packed["array"].data, dtype=np.float32).reshape(-1, packed["itemSize"])


def page_camera(commands: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """The framed view a page sets: (target, camera position) in the scene's coordinates [m].

    The drawing is shifted by −target (meshcat's orbit controls look at the origin), and the one
    camera object sits at its offset from the target in its y-up node: (x, y, z) → (x, z, −y).
    """
    (shift,) = [c for c in commands if c["type"] == "set_transform" and c["path"] == "/meshcat"]
    (camera,) = [c for c in commands if c["type"] == "set_object" and c["path"] == "/Cameras/default/rotated"]
    assert (
        camera["object"]["object"]["type"] == "PerspectiveCamera"
        and camera["object"]["object"]["fov"] == 75.0
    )
    target = -np.array(shift["matrix"]).reshape(4, 4, order="F")[:3, 3]
    x, y_up, z_back = camera["object"]["object"]["matrix"][12:15]
    for node in ("/Grid", "/Axes"):  # the floor and the axes move with the drawing
        (moved,) = [c for c in commands if c["type"] == "set_transform" and c["path"] == node]
        assert np.allclose(np.array(moved["matrix"]).reshape(4, 4, order="F")[:3, 3], -target)
    return target, target + np.array([x, -z_back, y_up])


def in_view(
    points: np.ndarray, target: np.ndarray, position: np.ndarray, aspect: float = MIN_ASPECT
) -> np.ndarray:
    """Where points fall in a 75° camera's picture, in units of the half field of view: (k, 2) (right, up)."""
    back = (position - target) / np.linalg.norm(position - target)
    right = np.cross(-back, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, -back)
    relative = np.asarray(points, dtype=float) - position
    depth = relative @ -back
    assert np.all(depth > 0.0), "a point behind the camera"
    tan = math.tan(math.radians(37.5))
    return np.column_stack([(relative @ right) / (depth * tan * aspect), (relative @ up) / (depth * tan)])


def line_points(commands: list[dict], path: str) -> np.ndarray:
    """The vertices of the line a page draws at ``path`` (k × 3) [m]."""
    (line,) = [c for c in commands if c["type"] == "set_object" and c["path"] == path]
    packed = line["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
    return np.frombuffer(packed.data, dtype=np.float32).reshape(-1, 3).astype(float)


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
    # labels are billboards: sprites with a picture, drawn over the scene
    labels = {
        c["path"]: c["object"] for c in commands if c["type"] == "set_object" and "/labels/" in c["path"]
    }
    assert set(labels) == {"/meshcat/labels/PVFC", "/meshcat/labels/DCCL", "/meshcat/labels/PVFC_flywheel"}
    for label in labels.values():
        (material,) = label["materials"]
        assert label["object"]["type"] == "Sprite" and material["type"] == "SpriteMaterial"
        assert (
            material["depthTest"] is False
            and label["textures"]
            and label["images"][0]["url"].startswith("data:image/png;base64,")
        )
    # the page opens meshcat's controls on the player and says where it is
    html = page.read_text()
    assert 'id="pvfc-note"' in html and "Animation player" in html and "viewer.gui.open()" in html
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
    # the camera frames both arms over their runs, the contours and the traced paths
    target, position = page_camera(commands)
    assert viewer.camera is not None
    assert np.allclose(viewer.camera.target, target) and np.allclose(viewer.camera.position, position)
    shown = []
    for name, result in (("PVFC", pvfc_run), ("DCCL", dccl_run)):
        offset = roots[f"/meshcat/{name}"][:3, 3]
        shown += [robot.joint_origins(qk) + offset for qk in result.q[::20]]
        shown += [line_points(commands, f"/meshcat/paths/{name}_{kind}") for kind in ("traced", "contour")]
    picture = in_view(np.vstack(shown), target, position)
    assert np.abs(picture).max() <= 0.9 + 1e-6  # inside the view, with a margin
    assert np.abs(picture).max() >= 0.75  # and filling most of it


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
    assert len(meshes) == robot.visuals.visual_model().ngeoms == 11  # link0–7, hand, two (locked) fingers
    # the meshes are embedded (the page needs no server), each once, as indexed binary triangles:
    # 3.1 MB of page where the COLLADA text made 15.6 MB
    compact = {c["path"].rsplit("/", 1)[-1]: c["object"]["geometries"][0]["data"] for c in meshes}
    assert all({"position", "normal", "color"} <= set(data["attributes"]) for data in compact.values())
    assert page.stat().st_size < 4_000_000
    # decimated, each visual keeps its full-resolution box to 2 mm, and that of the robot's collision
    # mesh (an independent file, a coarse hull around the visual) to 1 cm: the COLLADA unit and node
    # transforms were applied as three.js applies them
    for geometry in robot.visuals.visual_model().geometryObjects:
        name = geometry.name  # Pinocchio draws it at .../visuals/{name}
        box = np.array([mesh_positions(compact[name]).min(axis=0), mesh_positions(compact[name]).max(axis=0)])
        full = trimesh.load(geometry.meshPath, force="scene").bounds
        collision = trimesh.load(geometry.meshPath.replace("/visual/", "/collision/").replace(".dae", ".stl"))
        np.testing.assert_allclose(box, full, atol=2e-3, err_msg=name)
        np.testing.assert_allclose(box, collision.bounds, atol=1e-2, err_msg=name)


@pytest.mark.parametrize("azimuth, elevation", [(15.0, 40.0), (0.0, 10.0), (-70.0, 60.0), (120.0, 89.0)])
def test_camera_view_puts_every_point_in_view_centred_and_filling_it(azimuth, elevation):
    from pvfc.viz.viewer import FILL, camera_view

    rng = np.random.default_rng(7)
    points = rng.uniform(-1.0, 1.0, (300, 3)) * (1.5, 0.4, 0.8) + (2.0, -1.0, 0.5)
    view = camera_view(points, azimuth, elevation)
    picture = in_view(points, np.array(view.target), np.array(view.position))
    assert np.abs(picture).max() == pytest.approx(FILL, abs=1e-6)  # the nearest camera that fits them
    middle = 0.5 * (picture.max(axis=0) + picture.min(axis=0))
    assert np.abs(middle).max() < 1e-3  # the picture is centred, perspective and all
    a, e = math.radians(azimuth), math.radians(elevation)
    direction = np.subtract(view.position, view.target) / view.distance
    assert direction == pytest.approx([math.sin(a) * math.cos(e), -math.cos(a) * math.cos(e), math.sin(e)])


def test_animate_run_frames_the_robot_and_spins_its_flywheel(scara_runs, tmp_path):
    robot, _, pvfc_run, _ = scara_runs
    with animate_run(robot, pvfc_run, frame="tool") as viewer:
        page = viewer.save_html(tmp_path / "run.html")
    commands = scene_commands(page.read_text())
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    assert {
        "/meshcat/flywheels/robot/disc",
        "/meshcat/labels/robot_flywheel",
        "/meshcat/paths/robot",
    } <= objects
    assert "/meshcat/paths/robot/dots" in objects  # the path is drawn thick, not 1 px
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    tracks = {a["path"]: a["clip"] for a in animation["animations"]}
    flywheel = {t["name"]: t["keys"] for t in tracks["/meshcat/flywheels/robot"]["tracks"]}
    x, y, z, w = flywheel[".quaternion"][-1]["value"]
    angle = trapezoid(pvfc_run.flywheel_velocity, pvfc_run.t)
    assert math.cos(0.5 * angle) * w + math.sin(0.5 * angle) * z == pytest.approx(1.0, abs=1e-6)
    # the flywheel sits beside the arm's sweep, not under it
    disc = next(
        c for c in commands if c["type"] == "set_transform" and c["path"] == "/meshcat/flywheels/robot"
    )
    centre = np.array(disc["matrix"]).reshape(4, 4, order="F")[:3, 3]
    tool = line_points(commands, "/meshcat/paths/robot")
    assert centre[0] < tool[:, 0].min()
    target, position = page_camera(commands)
    assert np.abs(in_view(np.vstack([tool, centre]), target, position)).max() <= 0.9 + 1e-6


def test_pages_open_the_player_live_and_saved(tmp_path):
    with Viewer() as viewer:
        live = urllib.request.urlopen(viewer.url, timeout=10).read().decode("utf-8")
        script = urllib.request.urlopen(viewer.url + "main.min.js", timeout=10)
        assert script.status == 200 and len(script.read()) > 100_000  # meshcat's own files still served
        viewer.add_path(np.eye(3), "paths/a")
        saved = viewer.static_html()
    for page in (live, saved):
        assert page.count('id="pvfc-note"') == 1 and "viewer.gui.open()" in page
        assert page.index('id="pvfc-note"') < page.rindex("</body>")


def test_color_and_center_spellings(scara_runs, tmp_path):
    from pvfc.errors import InvalidParameterError

    robot, _, pvfc_run, _ = scara_runs
    circle = types.SimpleNamespace(radius=0.5, center=(0.2, -0.1), joints=(0, 1))  # matplotlib's spelling
    with Viewer() as viewer:
        compare_runs(robot, {"PVFC": pvfc_run}, contour=circle, viewer=viewer)
        viewer.add_path(np.eye(3), "paths/american", color=0xFF0000)
        viewer.add_path(np.eye(3), "paths/british", colour=0xFF0000)
        viewer.add_robot(robot, "painted", offset=(0.0, 3.0, 0.0), color=0x00FF00)
        with pytest.raises(InvalidParameterError, match="color=0xff0000 and colour=0x0000ff"):
            viewer.add_path(np.eye(3), "paths/both", color=0xFF0000, colour=0x0000FF)
        with pytest.raises(InvalidParameterError, match=r"expected \(k, 3\)"):
            viewer.add_path(np.ones((4, 2)), "paths/flat")
        commands = scene_commands(viewer.static_html())
    colours = {
        c["path"]: c["object"]["materials"][0]["color"]
        for c in commands
        if c["type"] == "set_object" and c["object"].get("materials")
    }
    assert colours["/meshcat/paths/american"] == colours["/meshcat/paths/british"] == 0xFF0000
    assert colours["/meshcat/paths/american/dots"] == 0xFF0000
    assert colours["/meshcat/painted/visuals/link1_0"] == 0x00FF00
    # the contour around `center`: q = center + 0.5 (cos θ, sin θ) gives the tool path drawn
    contour = line_points(commands, "/meshcat/paths/PVFC_contour")
    angle = np.linspace(0.0, 2.0 * math.pi, 200)
    q = np.column_stack([0.2 + 0.5 * np.cos(angle), -0.1 + 0.5 * np.sin(angle)])
    expected = np.array([robot.frame_position(qk, "tool") for qk in q])
    assert contour == pytest.approx(expected, abs=1e-6)


def test_display_applies_the_urdf_mesh_scale_and_frames_the_scaled_mesh(tmp_path):
    import pvfc

    cube = [f"v {x} {y} {z}" for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.1, 0.1)]
    faces = ["f 1 2 4 3", "f 5 7 8 6", "f 1 5 6 2", "f 3 4 8 7", "f 1 3 7 5", "f 2 6 8 4"]
    (tmp_path / "cube.obj").write_text("\n".join(cube + faces) + "\n")
    (tmp_path / "arm.urdf").write_text(
        textwrap.dedent(
            """\
            <robot name="scaled">
              <link name="base"/>
              <joint name="j" type="revolute">
                <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
                <limit effort="1" velocity="1" lower="-2" upper="2"/>
              </joint>
              <link name="arm">
                <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
                <visual><origin xyz="1 0 0"/><geometry><mesh filename="cube.obj" scale="2 2 2"/></geometry></visual>
              </link>
            </robot>
            """
        )
    )
    robot = pvfc.Robot.from_urdf(tmp_path / "arm.urdf")
    with Viewer() as viewer:
        view = viewer.add_robot(robot, "scaled", label=False)
        commands = scene_commands(viewer.static_html())
    (pose,) = [
        c for c in commands if c["type"] == "set_transform" and c["path"] == "/meshcat/scaled/visuals/arm_0"
    ]
    matrix = np.array(pose["matrix"]).reshape(4, 4, order="F")
    assert np.linalg.norm(matrix[:3, :3], axis=0) == pytest.approx(
        [2.0, 2.0, 2.0]
    )  # as Pinocchio's viewer does
    assert matrix[:3, 3] == pytest.approx([1.0, 0.0, 0.0])
    extent = view.extent(np.zeros(1))
    assert extent.min(axis=0) == pytest.approx([0.8, -0.2, -0.2]) and extent.max(axis=0) == pytest.approx(
        [1.2, 0.2, 0.2]
    )


def test_no_server_is_left_running():
    from pvfc.viz.scene import open_viewers

    assert open_viewers() == []
    mine = str(os.getpid())
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            cmdline = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"pvfc.viz.meshcat_server" in cmdline:
            assert mine.encode() not in cmdline, f"server {proc.name} of this test process still running"


def test_a_robot_without_visuals_is_animated_and_framed_by_its_joints(tmp_path):
    """A URDF of links with inertia only (robots/rrpc_arm.urdf): the page is written, the camera on its joints."""
    import pvfc

    robot = pvfc.Robot.from_urdf(Path(__file__).resolve().parents[2] / "robots" / "rrpc_arm.urdf")
    assert robot.visuals.visual_model().ngeoms == 0  # the URDF's own: none
    q0 = np.zeros(robot.nv)
    controller = pvfc.PVFC(
        robot, JointCircleField(dimension=robot.nv, joints=(0, 1), radius=0.3), energy=5.0, gamma=1.0
    )
    result = simulate(
        controller,
        q0 + [0.3, 0, 0, 0][: robot.nv],
        np.zeros(robot.nv),
        0.3,
        flywheel_velocity=1.0,
        progress=False,
    )
    with animate_run(robot, result) as viewer:
        page = viewer.save_html(tmp_path / "bare.html")
        extent = viewer._extents["robot"]
    assert page.stat().st_size > 10_000 and "set_animation" in page.read_text()
    assert extent.shape[1] == 3 and np.all(np.isfinite(extent)) and np.ptp(extent, axis=0).max() > 0.05
    # drawn as its skeleton: a ball at each joint, rods between them and to each body's centre of mass
    drawn = {
        c["path"].rsplit("/", 1)[-1] for c in scene_commands(page.read_text()) if c["type"] == "set_object"
    }
    joints = {f"stick_joint_{j}" for j in range(1, robot.model.njoints)}
    assert joints <= drawn and any(name.startswith("stick_link_") for name in drawn), sorted(drawn)
