"""Write ``propeller.obj``: a flat propeller of ``BLADES`` tapered blades around a round hub.

In the z = 0 plane, centred on the origin, 1 m tip radius, faces pointing to −z (toward a camera
on the −z side: an area emitter emits, and a one-sided BSDF reflects, on that side). Run
``python scenes/meshes/make_propeller.py`` to regenerate it.
"""

from __future__ import annotations

import math
from pathlib import Path

BLADES = 3
HUB_RADIUS = 0.12
HUB_SEGMENTS = 24
ROOT_WIDTH, TIP_WIDTH = 0.22, 0.12


def propeller_obj(blades: int = BLADES) -> str:
    verts: list[tuple[float, float]] = []
    faces: list[tuple[int, ...]] = []

    def polygon(points):
        start = len(verts) + 1
        verts.extend(points)
        # Counter-clockwise in (x, y) is a +z normal: list the fan clockwise for −z.
        for i in range(1, len(points) - 1):
            faces.append((start, start + i + 1, start + i))

    polygon(
        [
            (
                HUB_RADIUS * math.cos(2 * math.pi * k / HUB_SEGMENTS),
                HUB_RADIUS * math.sin(2 * math.pi * k / HUB_SEGMENTS),
            )
            for k in range(HUB_SEGMENTS)
        ]
    )
    for b in range(blades):
        phi = 2 * math.pi * b / blades
        c, s = math.cos(phi), math.sin(phi)
        quad = [
            (0.9 * HUB_RADIUS, -ROOT_WIDTH / 2),
            (1.0, -TIP_WIDTH / 2),
            (1.0, TIP_WIDTH / 2),
            (0.9 * HUB_RADIUS, ROOT_WIDTH / 2),
        ]
        polygon([(c * x - s * y, s * x + c * y) for x, y in quad])
    lines = [f"# {blades}-blade propeller, written by make_propeller.py"]
    lines += [f"v {x:.6f} {y:.6f} 0" for x, y in verts]
    lines += ["f " + " ".join(str(i) for i in f) for f in faces]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    Path(__file__).with_name("propeller.obj").write_text(propeller_obj())
