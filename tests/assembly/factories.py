"""Small assemblies built in code for tests: a hook plate above a catch block, one mate."""

from __future__ import annotations

import copy
from typing import Any

from unsnap.assembly import Assembly, parse_assembly


def one_mate_doc(**mate: Any) -> dict[str, Any]:
    """Two boxes: `plate` (the hook part, 0.2 x 0.1 x 0.01 m, at z = 0.1) and `block` (the
    catch part below it, 1 mm apart); one snap-fit at the plate's underside pulled out along
    -y, deflecting along +z. Keyword arguments override the mate's fields."""
    m: dict[str, Any] = {
        "name": "hook",
        "kind": "test",
        "hook_part": "plate",
        "catch_part": "block",
        "root": {
            "position": [0.0, 0.0, 0.0],
            "separation_axis": [0, -1, 0],
            "deflection_axis": [0, 0, 1],
        },
        "beam": {"length": 0.02, "thickness": 0.003, "width": 0.01},
        "undercut": 0.002,
        "entry_angle_deg": 30.0,
        "return_angle_deg": 45.0,
        "material": {"E": 1.3e9, "permissible_strain": 0.06, "friction": 0.4},
        "lateral": "free",
    }
    for k, v in mate.items():
        m[k] = v
    return {
        "name": "two_boxes",
        "target": "plate",
        "parts": [
            {
                "name": "block",
                "mass": 5.0,
                "primitive": {"box": [0.3, 0.2, 0.1]},
                "pose": {"position": [0, 0, 0.05]},
            },
            {
                "name": "plate",
                "mass": 0.5,
                "primitive": {"box": [0.2, 0.1, 0.01]},
                "pose": {"position": [0, 0, 0.106]},
            },
        ],
        "mates": [m],
    }


def one_mate(**mate: Any) -> Assembly:
    return parse_assembly(one_mate_doc(**mate), source="two_boxes.yaml")


def with_changes(doc: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A deep copy of `doc` with the item at dotted `path` (list indices as numbers) set;
    value None deletes it."""
    out = copy.deepcopy(doc)
    keys = path.split(".")
    node: Any = out
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    last: Any = int(keys[-1]) if isinstance(node, list) else keys[-1]
    if value is None:
        del node[last]
    else:
        node[last] = value
    return out
