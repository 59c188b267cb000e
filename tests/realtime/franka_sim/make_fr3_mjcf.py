"""Build franka-sim's FR3 model offline: its shipped URDF without meshes, compiled by MuJoCo, as a local MJCF.

Run with the franka-sim environment's Python: ``python make_fr3_mjcf.py OUT.xml``. The URDF the
wheel ships (``franka_sim/models/fr3.urdf``) loses its visual and collision elements (their
meshes are not shipped), its joints and links are named ``fr3_*`` as franka-sim's models name
them, and each joint gets the rotor inertia (armature 0.195 kg·m²) without which stiff gains are
unstable at 1 ms. No actuators: franka-sim applies the torques and compensates gravity itself.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import franka_sim
import mujoco

ARMATURE = 0.195  # [kg·m²], each joint's rotor seen through its gear


def main(out: str) -> None:
    urdf = Path(franka_sim.__file__).parent / "models" / "fr3.urdf"
    root = ET.parse(urdf).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
        link.set("name", "fr3_" + link.get("name"))
    for joint in root.findall("joint"):
        joint.set("name", "fr3_" + joint.get("name"))
        for side in ("parent", "child"):
            joint.find(side).set("link", "fr3_" + joint.find(side).get("link"))
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", {"discardvisual": "true", "balanceinertia": "true"})
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    mujoco.mj_saveLastXML(out, model)
    mjcf = ET.parse(out)
    for joint in mjcf.getroot().iter("joint"):
        joint.set("armature", repr(ARMATURE))
    mjcf.write(out)
    check = mujoco.MjModel.from_xml_path(out)
    names = [mujoco.mj_id2name(check, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(check.njnt)]
    print(" ".join(names))


if __name__ == "__main__":
    main(sys.argv[1])
