"""Writing and reading lenssim's outputs: EXR images, PNG previews, ``meta.json``, output folders.

Pure numpy + OpenEXR + Pillow (+ colour-science for the sRGB encoding): this package never imports
mitsuba or drjit, so renders can be inspected on a machine without them.

* :mod:`lenssim.io.atomic`: files and whole output folders that appear complete or not at all,
  replacing only what lenssim wrote (``docs/outputs.md``).
* :mod:`lenssim.io.outputs`: the output folder of a render, and the one record that becomes
  ``meta.json`` and the EXR header.
* :mod:`lenssim.io.exr`: linear float32 RGB with typed header attributes.
* :mod:`lenssim.io.png`: 8-bit sRGB previews with a documented exposure rule.
* :mod:`lenssim.io.meta`: strict-JSON metadata.
"""

from lenssim.io.atomic import (
    OutputDirError,
    atomic_output_dir,
    atomic_write_bytes,
    atomic_write_text,
    check_replaceable,
    probe_output_dir,
)
from lenssim.io.exr import read_exr, write_exr
from lenssim.io.meta import read_meta_json, to_jsonable, write_meta_json
from lenssim.io.outputs import OutputError, check_output_dir, exr_header, output_record, write_outputs
from lenssim.io.png import preview_scale, to_srgb8, write_png, write_png_pixels

__all__ = [
    "OutputDirError",
    "OutputError",
    "atomic_output_dir",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_dir",
    "check_replaceable",
    "exr_header",
    "output_record",
    "preview_scale",
    "probe_output_dir",
    "read_exr",
    "read_meta_json",
    "to_jsonable",
    "to_srgb8",
    "write_exr",
    "write_meta_json",
    "write_outputs",
    "write_png",
    "write_png_pixels",
]
