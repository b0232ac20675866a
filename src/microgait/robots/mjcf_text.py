"""MJCF text of a compiled :class:`mujoco.MjSpec` at full double precision.

``MjSpec.to_xml`` prints every number with ``%g`` (6 significant digits), so a saved model
differs from the one microgait simulates: inertias by ~3e-6 relative, joint ranges by
~5e-6 rad. :func:`spec_to_xml` writes MuJoCo's own XML and then puts back, attribute by
attribute, the exact value the spec holds (``repr``: 17 significant digits at most), so the
file compiles to the same model. A value is replaced only where the printed one agrees with
the spec's to the printed precision; anything else (colours, which are float32, and any
attribute this table does not know) is left as MuJoCo wrote it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

#: Attributes written back, per element tag: XML name -> spec attribute name.
_POSE = {"pos": "pos", "quat": "quat"}
_ATTRIBUTES: dict[str, dict[str, str]] = {
    "body": _POSE,
    # MuJoCo writes a body's compiled (principal) inertia: restored from the model
    "inertial": {"pos": "ipos", "quat": "iquat", "mass": "mass", "diaginertia": "inertia"},
    "joint": {
        **_POSE,
        "axis": "axis",
        "range": "range",
        "armature": "armature",
        "damping": "damping",
        "stiffness": "stiffness",
        "frictionloss": "frictionloss",
        "ref": "ref",
        "springref": "springref",
    },
    "freejoint": {},
    "geom": {
        **_POSE,
        "size": "size",
        "fromto": "fromto",
        "friction": "friction",
        "gap": "gap",
        "margin": "margin",
        "mass": "mass",
        "density": "density",
    },
    "site": {**_POSE, "size": "size"},
    "camera": {**_POSE, "fovy": "fovy"},
    "light": {"pos": "pos", "dir": "dir"},
}
_ACTUATOR = {"ctrlrange": "ctrlrange", "forcerange": "forcerange", "gear": "gear"}
#: Largest relative gap between a value and its ``%g`` print (6 significant digits).
_PRINT_TOLERANCE = 1e-5


def spec_to_xml(spec: mujoco.MjSpec) -> str:
    """MJCF of ``spec`` (compiled first, as ``to_xml`` needs) with exact numbers."""
    model = spec.compile()
    root = ET.fromstring(spec.to_xml())
    worldbody = root.find("worldbody")
    if worldbody is not None:
        _restore_body(worldbody, spec.worldbody, model)
    for element in root.iterfind("actuator/*"):
        name = element.get("name")
        if name:
            _restore(element, spec.actuator(name), _ACTUATOR)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def _restore_body(element: ET.Element, body: mujoco.MjsBody, model: mujoco.MjModel) -> None:
    """Restore ``element`` (a ``<body>`` or ``<worldbody>``) and everything in it."""
    if element.tag == "body":
        _restore(element, body, _ATTRIBUTES["body"])
    children = {
        "geom": iter(body.geoms),
        "site": iter(body.sites),
        "joint": iter(body.joints),
        "camera": iter(body.cameras),
        "light": iter(body.lights),
        "body": iter(body.bodies),
    }
    for child in element:
        if child.tag == "inertial":
            _restore(child, model.body(body.name), _ATTRIBUTES["inertial"])
            continue
        items = children.get("joint" if child.tag == "freejoint" else child.tag)
        item = next(items, None) if items is not None else None
        if item is None or (child.get("name") or "") != item.name:
            continue  # not the element expected in this place: left as written
        if child.tag == "body":
            _restore_body(child, item, model)
        else:
            _restore(child, item, _ATTRIBUTES[child.tag])


def _restore(element: ET.Element, item: object, names: dict[str, str]) -> None:
    for xml_name, spec_name in names.items():
        text = element.get(xml_name)
        if text is None or not hasattr(item, spec_name):
            continue
        exact = np.atleast_1d(np.asarray(getattr(item, spec_name), dtype=float))
        try:
            printed = np.array(text.split(), dtype=float)
        except ValueError:
            continue
        exact = exact[: len(printed)]
        if len(exact) == len(printed) and np.allclose(
            printed, exact, rtol=_PRINT_TOLERANCE, atol=0.0
        ):
            element.set(xml_name, " ".join(repr(float(v) + 0.0) for v in exact))


__all__ = ["spec_to_xml"]
