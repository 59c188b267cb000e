"""Mesh paths stay inside the description's folders: no `..`, absolute path or symbolic link leads out."""

from __future__ import annotations

import os
import struct

import pytest

import pvfc


def stl(label: bytes = b"tetrahedron") -> bytes:
    """A binary STL tetrahedron (MuJoCo reads binary STL of a solid only); ``label`` goes in its header."""
    corners = [(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0), (0, 0, 0.1)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    facets = b"".join(
        struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *corners[k]) for k in face) + b"\0\0"
        for face in faces
    )
    return label.ljust(80, b" ") + struct.pack("<I", len(faces)) + facets


ARM = """<robot name="arm">
  <link name="base"/>
  <link name="forearm">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><geometry><mesh filename="{visual}"/></geometry></visual>
    <collision><geometry><mesh filename="{collision}"/></geometry></collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="base"/><child link="forearm"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="2"/>
  </joint>
</robot>
"""


@pytest.fixture
def layout(tmp_path):
    """tmp/secret.stl (planted), tmp/ws/pkg/urdf/arm.urdf, tmp/ws/pkg/meshes/arm.stl."""
    (tmp_path / "secret.stl").write_bytes(stl(b"PLANTED-SECRET"))
    package = tmp_path / "ws" / "pkg"
    (package / "urdf").mkdir(parents=True)
    (package / "meshes").mkdir()
    (package / "meshes" / "arm.stl").write_bytes(stl())
    (package / "urdf" / "arm.stl").write_bytes(stl())
    return tmp_path


def arm(layout, visual, collision=None, **options):
    path = layout / "ws" / "pkg" / "urdf" / "arm.urdf"
    path.write_text(ARM.format(visual=visual, collision=collision or visual))
    return pvfc.Robot.from_urdf(path, **options)


def refusal(robot) -> pvfc.URDFError:
    with pytest.raises(pvfc.URDFError) as info:
        robot.visuals.visual_model()
    return info.value


@pytest.mark.parametrize(
    "mesh",
    [
        "package://pkg/../../../secret.stl",  # `..` out of the package
        "package://pkg/meshes/../../../../secret.stl",
        "{root}/secret.stl",  # absolute, outside
        "file://{root}/secret.stl",
        "../../../secret.stl",  # relative, outside
    ],
)
def test_a_mesh_outside_the_description_folders_is_refused(layout, mesh):
    mesh = mesh.format(root=layout)
    robot = arm(layout, mesh)  # loading reads no mesh: the dynamics need none
    err = refusal(robot)
    assert err.source == str(layout / "ws" / "pkg" / "urdf" / "arm.urdf")
    assert err.element.startswith("link 'forearm' <mesh filename=")
    assert mesh in err.element
    assert "PLANTED-SECRET" not in str(err)


def test_a_symbolic_link_out_of_the_folder_is_refused(layout):
    os.symlink(layout / "secret.stl", layout / "ws" / "pkg" / "urdf" / "innocent.stl")
    err = refusal(arm(layout, "innocent.stl"))
    assert err.element == "link 'forearm' <mesh filename='innocent.stl'>"
    assert f"resolves to {layout / 'secret.stl'}" in err.problem


@pytest.mark.parametrize(
    "mesh", ["arm.stl", "{folder}/arm.stl", "file://{folder}/arm.stl", "./sub/../arm.stl"]
)
def test_a_mesh_inside_the_urdf_folder_is_loaded(layout, mesh):
    folder = layout / "ws" / "pkg" / "urdf"
    geometry = arm(layout, mesh.format(folder=folder)).visuals.visual_model()
    assert geometry.ngeoms == 1
    assert geometry.geometryObjects[0].meshPath == str(folder / "arm.stl")


def test_package_paths_resolve_inside_their_package(layout):
    robot = arm(layout, "package://pkg/meshes/arm.stl", package_dirs=[str(layout / "ws")])
    assert robot.visuals.visual_model().geometryObjects[0].meshPath == str(
        layout / "ws" / "pkg" / "meshes" / "arm.stl"
    )
    err = refusal(arm(layout, "package://pkg/../secret.stl", package_dirs=[str(layout / "ws")]))
    assert "leaves its package 'pkg'" in err.problem


def test_the_parent_folder_is_trusted_only_when_it_is_a_ros_package(layout):
    """`../meshes/…` of the urdf/ + meshes/ layout: the parent holds a package.xml, or it is not read."""
    err = refusal(arm(layout, "../meshes/arm.stl"))
    assert "allowed_mesh_dirs" in err.problem
    (layout / "ws" / "pkg" / "package.xml").write_text("<package/>")
    assert arm(layout, "../meshes/arm.stl").visuals.visual_model().ngeoms == 1
    # the default package search finds package://pkg two levels up, inside that package
    assert arm(layout, "package://pkg/meshes/arm.stl").visuals.visual_model().ngeoms == 1


def test_allowed_mesh_dirs_let_a_folder_in(layout):
    robot = arm(layout, str(layout / "secret.stl"), allowed_mesh_dirs=[str(layout)])
    assert robot.visuals.visual_model().ngeoms == 1
    assert str(layout) in robot.mesh_dirs
    # the allowance survives a copy
    assert robot.with_scaled_inertia(2.0).mesh_dirs == robot.mesh_dirs


def test_collision_meshes_are_confined_too(layout):
    err = refusal(arm(layout, "arm.stl", collision=str(layout / "secret.stl")))
    assert str(layout / "secret.stl") in err.element


def test_the_mujoco_plant_resolves_meshes_through_the_same_confinement(layout):
    pytest.importorskip("mujoco")
    from pvfc.simulation.mujoco_plant import mujoco_model

    with pytest.raises(pvfc.URDFError) as info:
        mujoco_model(arm(layout, "arm.stl", collision="package://pkg/../../../secret.stl"))
    assert info.value.element == "link 'forearm' <mesh filename='package://pkg/../../../secret.stl'>"
    model = mujoco_model(arm(layout, "arm.stl"))
    assert model.nq == 1
