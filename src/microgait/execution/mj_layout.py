"""Where MuJoCo keeps things in memory: its shared library and the layout of ``mjData``
and ``mjContact``, from MuJoCo's own introspection of its headers.

The compiled loop (:mod:`microgait.execution.kernel`) calls MuJoCo's C functions by address
and reads ``mjData`` fields (the bad-state counters, the contact list, the time) in place;
this module finds those addresses and offsets, each checked where it can be.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
from typing import Any

import mujoco
import numpy as np


def libmujoco() -> ctypes.CDLL:
    """The MuJoCo shared library the ``mujoco`` package itself loaded."""
    folder = os.path.dirname(mujoco.__file__)
    names = (
        sorted(glob.glob(os.path.join(folder, "libmujoco.so*")))
        + sorted(glob.glob(os.path.join(folder, "libmujoco*.dylib")))
        + sorted(glob.glob(os.path.join(folder, "mujoco*.dll")))
    )
    if not names:
        raise OSError(f"no MuJoCo shared library in {folder}")
    return ctypes.CDLL(names[0])


_CTYPES = {
    "mjtSize": ctypes.c_int64,
    "size_t": ctypes.c_size_t,
    "uintptr_t": ctypes.c_size_t,
    "int": ctypes.c_int,
    "mjtNum": ctypes.c_double,
    "mjtBool": ctypes.c_bool,
    "mjtByte": ctypes.c_ubyte,
}


def _ctype(node: Any, structs: dict) -> Any:
    """ctypes type of an introspected field type (values, arrays, the few structs)."""
    from mujoco.introspect import ast_nodes

    if isinstance(node, ast_nodes.ArrayType):
        t = _ctype(node.inner_type, structs)
        for n in reversed(node.extents):
            t = t * n
        return t
    if isinstance(node, ast_nodes.PointerType):
        return ctypes.c_void_p
    name = node.name
    if name in _CTYPES:
        return _CTYPES[name]
    if name in structs:
        return _struct(name, structs, len(structs[name].fields))
    raise TypeError(f"no ctypes type for {name}")


def _struct(name: str, structs: dict, n_fields: int) -> type:
    fields = [(f.name, _ctype(f.type, structs)) for f in structs[name].fields[:n_fields]]
    return type(name + "_prefix", (ctypes.Structure,), {"_fields_": fields})


@functools.cache
def data_offset(field: str) -> int:
    """Byte offset of ``mjData.<field>``, from MuJoCo's own introspection of its headers."""
    from mujoco.introspect import structs as introspect

    structs = introspect.STRUCTS
    names = [f.name for f in structs["mjData"].fields]
    prefix = _struct("mjData", structs, names.index(field) + 1)
    return int(getattr(prefix, field).offset)


@functools.cache
def contact_layout() -> tuple[int, int, int]:
    """``sizeof(mjContact)`` and the byte offsets of its ``dist`` and ``geom`` fields."""
    from mujoco.introspect import structs as introspect

    structs = introspect.STRUCTS
    layout = _struct("mjContact", structs, len(structs["mjContact"].fields))
    return ctypes.sizeof(layout), layout.dist.offset, layout.geom.offset  # type: ignore[attr-defined]


def data_view(data: mujoco.MjData, field: str, ctype: Any, n: int = 1) -> np.ndarray:
    """A numpy view of ``n`` values of ``mjData.<field>`` (valid while ``data`` lives)."""
    return np.ctypeslib.as_array((ctype * n).from_address(data._address + data_offset(field)))


@functools.cache
def warning_offset() -> int:
    """Byte offset of ``mjData.warning`` (the bad-state counters), from MuJoCo's own
    introspection of its headers, checked against a live MjData."""
    offset = data_offset("warning")
    # check: counters written through the bindings read back at the offset
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    data = mujoco.MjData(model)
    n = len(data.warning)
    for i in range(n):
        data.warning[i].number = 1000 + 7 * i
    raw = (ctypes.c_int * (2 * n)).from_address(data._address + offset)
    ok = all(raw[2 * i + 1] == 1000 + 7 * i for i in range(n))
    for i in range(n):
        data.warning[i].number = 0
    if not ok:
        raise OSError("mjData.warning is not where MuJoCo's introspection puts it")
    return offset
