"""Differential check of the scene schema against the pydantic version it replaced.

The schema moved off pydantic onto ``lenssim/scene/_model.py`` after commit 3a6a3f9. This tool
runs the same scene variants through ``lenssim info`` of two trees, in-process, and compares the
exit status, the last stderr line (the located message), the number of stderr lines, and for a
valid scene its ``model_dump(mode="json")``, its ``model_dump(exclude_unset=True)`` and a pickle
round trip.

The corpus (deterministic: sorted files, ``random.Random(7)``): the shipped scenes; scene texts
found in the old tree's test modules (string constants, module globals, ``--set`` cases); every
key of every shipped scene deleted, replaced by 18 bad or edge values, list/dict/type/misspelt-key
mutations; ``--set``/``--unset`` mutations of half the scalar keys; 122 hand-written probes of
unions, tags, nested spectra, non-string keys and error bounds. ``run`` takes every variant that
is not a mutation and a seeded sample of ``--sample`` mutations (12 000 by default; 0: all).

How to run (from the repository root; pydantic and PyYAML installed, e.g. in .venv)::

    git archive 3a6a3f9 | (mkdir -p /tmp/oldtree && tar -x -C /tmp/oldtree)
    .venv/bin/python tools/schema_diffcheck.py all --old-tree /tmp/oldtree --new-tree . \\
        --workdir /tmp/diffcheck

``all`` is ``build`` (the corpus, from the old tree's scenes and tests), ``run`` on each tree (a
subprocess with the tree first on ``PYTHONPATH``; about 2-3 minutes a tree on one core), then
``compare`` (prints the counts and the first differing variants). Each step can be run alone::

    python tools/schema_diffcheck.py build --old-tree /tmp/oldtree --out /tmp/diffcheck/corpus.json
    python tools/schema_diffcheck.py run --tree /tmp/oldtree --corpus /tmp/diffcheck/corpus.json \\
        --assets /tmp/oldtree/scenes --out /tmp/diffcheck/old.json
    python tools/schema_diffcheck.py compare /tmp/diffcheck/old.json /tmp/diffcheck/new.json

Last run (2026-12-16, new tree at d696b4a, pydantic 2.14.4, Python 3.11.7): the corpus 41 564
variants (the same bytes as the first, uncommitted run's), 12 398 run, 1 467 valid and 10 931
refused by the old tree; 1 differs, in the message only: ``probe:bool_key`` (a YAML key
``true``) is located ``camera[True]`` where pydantic's tree wrote ``camera[1]``.

After the attack5 fixes (863ea89): 22 differ, in the message only, all intended: 16 "did you
mean" lists now name the keys of the list item the path indexes (both trees used item 0), 5
non-string keys are named as YAML writes them (``camera[1]`` → ``camera.true``), and one scene
with both a top-level integer key and no ``camera`` now reports the missing camera first.
"""

import argparse
import ast
import collections
import contextlib
import copy
import importlib.util
import io
import json
import math
import os
import pickle
import random
import subprocess
import sys
import time
from pathlib import Path

FIELDS = ("rc", "err", "nerr", "json", "unset", "load_exc")


def build_corpus(root: Path) -> list[dict]:
    """The variants ``{id, text, overrides}`` made from the old tree at ``root``."""
    import yaml

    out = []
    seen = set()

    def add(vid, text, overrides=()):
        key = (text, tuple(overrides))
        if key in seen:
            return
        seen.add(key)
        out.append({"id": vid, "text": text, "overrides": list(overrides)})

    def looks_like_scene(s):
        if not isinstance(s, str) or "camera" not in s and "render" not in s and "objects" not in s:
            return False
        try:
            d = yaml.safe_load(s)
        except Exception:
            return "camera" in s and ":" in s  # bad YAML on purpose: keep
        return isinstance(d, dict)

    # 1. shipped scenes
    SCENES = sorted((root / "scenes").glob("*.yaml"))
    for p in SCENES:
        add(f"scene:{p.name}", p.read_text())

    # 2. test modules
    GOOD = None
    sys.path.insert(0, str(root))
    test_files = sorted(set((root / "tests").rglob("test_*.py")))
    for tf in test_files:
        src = tf.read_text()
        if "camera" not in src:
            continue
        rel = tf.relative_to(root)
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, ast.Constant) and looks_like_scene(node.value):
                add(f"ast:{rel}:{node.lineno}", node.value)
        if "physics" in rel.parts:
            continue
        try:
            spec = importlib.util.spec_from_file_location(f"_t_{tf.stem}", tf)
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
        except Exception as exc:
            print("skip import", rel, exc, file=sys.stderr)
            continue
        if tf.name == "test_cli_bad_input.py":
            GOOD = mod.GOOD

        def walk(v, path, depth=0, rel=rel):
            if depth > 4:
                return
            if isinstance(v, str):
                if looks_like_scene(v):
                    add(f"glob:{rel}:{path}", v)
            elif isinstance(v, (list, tuple)):
                # (id, text, ...) with --set specs beside
                strs = [x for x in v if isinstance(x, str)]
                scene_txt = [x for x in strs if looks_like_scene(x)]
                sets = [
                    x for x in v if isinstance(x, (list, tuple)) and x and all(isinstance(y, str) for y in x)
                ]
                for s in sets:
                    flat = [y for y in s if y != "--set"]
                    if scene_txt and all("=" in y or y.startswith("--unset") for y in flat):
                        add(f"glob:{rel}:{path}:sets", scene_txt[0], flat)
                for i, x in enumerate(v):
                    walk(x, f"{path}[{i}]", depth + 1)
            elif isinstance(v, dict):
                for k, x in v.items():
                    walk(x, f"{path}.{k}", depth + 1)

        for name, v in vars(mod).items():
            if not name.startswith("__") and isinstance(v, (str, list, tuple, dict)):
                walk(v, name)
        if tf.name == "test_cli_bad_input.py":
            for case in mod.SET_CASES:
                add(f"set:{case[0]}", mod.GOOD, [case[1]])
    n_tests = len(out) - len(SCENES)

    # 3. mutations of the shipped scenes
    BAD_VALUES = [
        ("str", "xyz"),
        ("bool", True),
        ("list", [1]),
        ("dict", {"a": 1}),
        ("null", None),
        ("neg", -1),
        ("zero", 0),
        ("nan", math.nan),
        ("inf", math.inf),
        ("big", 1e300),
        ("float", 2.5),
        ("int", 3),
        ("list3", [1, 2, 3]),
        ("auto", "auto"),
        ("emptylist", []),
        ("negf", -0.5),
        ("huge_int", 10**20),
        ("strnum", "4"),
    ]

    def paths(node, p=()):
        yield p, node
        if isinstance(node, dict):
            for k, v in node.items():
                yield from paths(v, (*p, k))
        elif isinstance(node, list):
            for i, v in enumerate(node[:3]):
                yield from paths(v, (*p, i))

    def get_parent(d, p):
        n = d
        for part in p[:-1]:
            n = n[part]
        return n

    def dump(d):
        return yaml.safe_dump(d, sort_keys=False, default_flow_style=None, width=200)

    rng = random.Random(7)
    for sp in SCENES:
        base = yaml.safe_load(sp.read_text())
        for p, val in list(paths(base)):
            if not p:
                continue
            tag = f"mut:{sp.stem}:{'.'.join(map(str, p))}"
            # delete
            d = copy.deepcopy(base)
            par = get_parent(d, p)
            del par[p[-1]]
            add(tag + ":del", dump(d))
            # replacement values
            for name, bad in BAD_VALUES:
                d = copy.deepcopy(base)
                get_parent(d, p)[p[-1]] = copy.deepcopy(bad)
                add(f"{tag}:{name}", dump(d))
            if isinstance(val, list) and val:
                for name, newv in [
                    ("one", val[:1]),
                    ("extra_item", val + [val[-1]]),
                    ("str_item", ["x"] + val[1:]),
                ]:
                    d = copy.deepcopy(base)
                    get_parent(d, p)[p[-1]] = copy.deepcopy(newv)
                    add(f"{tag}:{name}", dump(d))
            if isinstance(val, dict):
                d = copy.deepcopy(base)
                get_parent(d, p)[p[-1]] = {**val, "bogus_key": 1}
                add(f"{tag}:extra", dump(d))
                for k in list(val)[:4]:
                    if isinstance(k, str) and len(k) > 3:
                        d = copy.deepcopy(base)
                        tgt = get_parent(d, p)[p[-1]]
                        tgt[k[:-1] + ("x" if k[-1] != "x" else "y")] = tgt.pop(k)
                        add(f"{tag}:misspell:{k}", dump(d))
                if "type" in val:
                    for t in ("spherex", 5, None, ["sphere"]):
                        d = copy.deepcopy(base)
                        get_parent(d, p)[p[-1]]["type"] = t
                        add(f"{tag}:type={t}", dump(d))
        # top-level extras
        d = copy.deepcopy(base)
        d["bogus"] = 1
        add(f"mut:{sp.stem}:top-extra", dump(d))
        # overrides path (located at --set)
        for p, val in list(paths(base)):
            if len(p) >= 2 and not isinstance(val, (dict, list)) and rng.random() < 0.5:
                key = ".".join(str(x) if not isinstance(x, int) else f"[{x}]" for x in p).replace(".[", "[")
                for v in ("-1", "x", ".nan", "[1, 2]", "true"):
                    add(f"setmut:{sp.stem}:{key}={v}", sp.read_text(), [f"{key}={v}"])
                add(f"setmut:{sp.stem}:unset {key}", sp.read_text(), [f"--unset {key}"])

    # hand-written extra probes (union shapes, nested spectral, tags, non-str keys)
    G = GOOD
    probes = {
        "time_slices_str": G.replace("{spp: 4}", "{spp: 4, time_slices: x}"),
        "time_slices_0": G.replace("{spp: 4}", "{spp: 4, time_slices: 0}"),
        "time_slices_float": G.replace("{spp: 4}", "{spp: 4, time_slices: 2.0}"),
        "time_slices_auto": G.replace("{spp: 4}", "{spp: 4, time_slices: auto}"),
        "aovs_twice": G.replace("{spp: 4}", "{spp: 4, aovs: [depth, depth]}"),
        "aovs_bad": G.replace("{spp: 4}", "{spp: 4, aovs: [depth, colour]}"),
        "aovs_str": G.replace("{spp: 4}", "{spp: 4, aovs: depth}"),
        "exposure_auto": G.replace("  f_number: 2.0", "  f_number: 2.0\n  exposure_s: auto"),
        "exposure_x": G.replace("  f_number: 2.0", "  f_number: 2.0\n  exposure_s: x"),
        "exposure_big": G.replace("  f_number: 2.0", "  f_number: 2.0\n  exposure_s: 4000"),
        "exposure_neg": G.replace("  f_number: 2.0", "  f_number: 2.0\n  exposure_s: -1"),
        "exposure_list": G.replace("  f_number: 2.0", "  f_number: 2.0\n  exposure_s: [1]"),
        "diffraction_true": G.replace("  f_number: 2.0", "  f_number: 2.0\n  diffraction: true"),
        "diffraction_bad": G.replace("  f_number: 2.0", "  f_number: 2.0\n  diffraction: 3"),
        "vignetting_one": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  vignetting: {stop_diameter_mm: 30, stop_distance_mm: 10}"
        ),
        "vignetting_bad": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  vignetting: {stop_diameter_mm: -30, stop_distance_mm: 10}"
        ),
        "vignetting_list_bad": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  vignetting: [{stop_diameter_mm: 30}]"
        ),
        "vignetting_str": G.replace("  f_number: 2.0", "  f_number: 2.0\n  vignetting: x"),
        "neg_big": G.replace("radius: 0.2", "radius: -1e300"),
        "int_key": G.replace("  f_number: 2.0", "  f_number: 2.0\n  1: 2"),
        "bool_key": G.replace("  f_number: 2.0", "  f_number: 2.0\n  true: 2"),
        "obj_str": G.replace(
            "  - {type: sphere, center: [0, 0, 3], radius: 0.2, emission: 1.0}", "  - sphere"
        ),
        "obj_list": G.replace("  - {type: sphere, center: [0, 0, 3], radius: 0.2, emission: 1.0}", "  - [1]"),
        "obj_notype": G.replace("type: sphere, ", ""),
        "obj_type_int": G.replace("type: sphere", "type: 5"),
        "obj_type_list": G.replace("type: sphere", "type: [sphere]"),
        "obj_type_null": G.replace("type: sphere", "type: null"),
        "objects_dict": G.replace(
            "objects:\n  - {type: sphere, center: [0, 0, 3], radius: 0.2, emission: 1.0}",
            "objects: {type: sphere}",
        ),
        "emission_spectral_bad": G.replace("emission: 1.0", "emission: {illuminant: D65, scale: -1}"),
        "emission_spectral_extra": G.replace("emission: 1.0", "emission: {illuminant: D65, bogus: 1}"),
        "emission_spectral_two": G.replace("emission: 1.0", "emission: {illuminant: D65, colorchecker: 1}"),
        "emission_spectral_wl": G.replace("emission: 1.0", "emission: {spectrum: [[500, 1], [400, 1]]}"),
        "emission_spectral_wl3": G.replace("emission: 1.0", "emission: {spectrum: [[500, 1, 2], [400, 1]]}"),
        "emission_str": G.replace("emission: 1.0", "emission: bright"),
        "emission_bool": G.replace("emission: 1.0", "emission: true"),
        "emission_rgb2": G.replace("emission: 1.0", "emission: [1, 2]"),
        "emission_nan": G.replace("emission: 1.0", "emission: .nan"),
        "emission_neg": G.replace("emission: 1.0", "emission: -1"),
        "refl_cb_bad": G.replace(
            "emission: 1.0", "reflectance: {checkerboard: {squares: [0, 2], colors: [0.1, 0.9]}}"
        ),
        "refl_cb_colors": G.replace(
            "emission: 1.0", "reflectance: {checkerboard: {squares: [2, 2], colors: [0.1, 1.9]}}"
        ),
        "refl_cb_extra": G.replace(
            "emission: 1.0", "reflectance: {checkerboard: {squares: [2, 2], colors: [0.1, 0.9]}, x: 1}"
        ),
        "refl_img_extra": G.replace("emission: 1.0", "reflectance: {image: a.png, scale: 2}"),
        "refl_img_int": G.replace("emission: 1.0", "reflectance: {image: 5}"),
        "refl_map": G.replace("emission: 1.0", "reflectance: {foo: 1}"),
        "refl_big": G.replace("emission: 1.0", "reflectance: 2"),
        "bsdf_notype": G.replace("emission: 1.0", "bsdf: {material: Al}"),
        "bsdf_str": G.replace("emission: 1.0", "bsdf: conductor"),
        "bsdf_intkey": G.replace("emission: 1.0", "bsdf: {type: conductor, 1: 2}"),
        "light_const_bad": G + "lights:\n  - {type: constant, radiance: -1}\n",
        "light_const_missing": G + "lights:\n  - {type: constant}\n",
        "light_spot": G
        + "lights:\n  - {type: spot, position: [0,0,0], look_at: [0,0,1], intensity: 1, "
        + "cutoff_angle_deg: 95}\n",
        "light_badtype": G + "lights:\n  - {type: area, radiance: 1}\n",
        "light_notype": G + "lights:\n  - {radiance: 1}\n",
        "light_str": G + "lights:\n  - sun\n",
        "lights_dict": G + "lights: {type: constant, radiance: 1}\n",
        "wb_str": G + "pipeline: {white_balance: gray_world}\n",
        "wb_bad": G + "pipeline: {white_balance: grey}\n",
        "wb_gains": G + "pipeline: {white_balance: {gains: [1, 2, 3]}}\n",
        "wb_gains_bad": G + "pipeline: {white_balance: {gains: [1, 2]}}\n",
        "wb_int": G + "pipeline: {white_balance: 5}\n",
        "cc_str": G + "pipeline: {color_correction: foo}\n",
        "cc_matrix": G + "pipeline: {color_correction: {matrix: [[1,0,0],[0,1,0],[0,0,1]]}}\n",
        "cc_matrix_bad": G + "pipeline: {color_correction: {matrix: [[1,0,0],[0,1,0]]}}\n",
        "cc_matrix_extra": G + "pipeline: {color_correction: {matrix: [[1,0,0],[0,1,0],[0,0,1]], x: 1}}\n",
        "cc_matrix_nan": G + "pipeline: {color_correction: {matrix: [[1,0,0],[0,.nan,0],[0,0,1]]}}\n",
        "cc_int": G + "pipeline: {color_correction: 3}\n",
        "pipeline_str": G + "pipeline: yes\n",
        "pipeline_null": G + "pipeline: null\n",
        "scale_list": G + "  - {type: mesh, file: meshes/bunny.obj, transform: {scale: [1, 2]}}\n",
        "scale_list_neg": G + "  - {type: mesh, file: meshes/bunny.obj, transform: {scale: [1, 2, -3]}}\n",
        "scale_str": G + "  - {type: mesh, file: meshes/bunny.obj, transform: {scale: big}}\n",
        "scale_neg": G + "  - {type: mesh, file: meshes/bunny.obj, transform: {scale: -1}}\n",
        "scale_ok_int": G + "  - {type: mesh, file: meshes/bunny.obj, transform: {scale: 2}}\n",
        "pose_R_short": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  pose: {R: [[1,0,0],[0,1,0]], t: [0,0,0]}"
        ),
        "pose_R_bad_item": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  pose: {R: [[1,0,0],[0,1],[0,0,1]], t: [0,0,0]}"
        ),
        "pose_R_long_bad": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  pose: {R: [[1,0,0],[0,x,0],[0,0,1],[1,1,1]], t: [0,0,0]}"
        ),
        "pose_R_ok": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  pose: {R: [[1,0,0],[0,1,0],[0,0,1]], t: [0,0,1]}"
        ),
        "vec_long_bad": G.replace("center: [0, 0, 3]", "center: [0, x, 3, 4]"),
        "vec_long": G.replace("center: [0, 0, 3]", "center: [0, 0, 3, 4, 5]"),
        "vec_short_bad": G.replace("center: [0, 0, 3]", "center: [x]"),
        "vec_empty": G.replace("center: [0, 0, 3]", "center: []"),
        "res_one": G.replace("[32, 24]", "[32]"),
        "res_float": G.replace("[32, 24]", "[32.0, 24]"),
        "res_big": G.replace("[32, 24]", "[32, 100000]"),
        "res_bool": G.replace("[32, 24]", "[true, 24]"),
        "spp_bool": G.replace("{spp: 4}", "{spp: true}"),
        "spp_float": G.replace("{spp: 4}", "{spp: 4.0}"),
        "spp_big": G.replace("{spp: 4}", "{spp: 99999999999}"),
        "spp_huge": G.replace("{spp: 4}", "{spp: 999999999999999999999999999999}"),
        "seed_neg": G.replace("{spp: 4}", "{spp: 4, seed: -1}"),
        "seed_big": G.replace("{spp: 4}", "{spp: 4, seed: 4294967296}"),
        "integrator_bad": G.replace("{spp: 4}", "{spp: 4, integrator: volpath}"),
        "sampler_bad": G.replace("{spp: 4}", "{spp: 4, sampler: sobol}"),
        "sampler_int": G.replace("{spp: 4}", "{spp: 4, sampler: 1}"),
        "variant_int": G.replace("{spp: 4}", "{spp: 4, variant: 1}"),
        "render_list": G.replace("render: {spp: 4}", "render: [1]"),
        "render_null": G.replace("render: {spp: 4}", "render: null"),
        "camera_str": "camera: pinhole\n",
        "camera_null": "camera:\n",
        "name_int": G.replace("name: bad", "name: 5"),
        "top_list": "- 1\n- 2\n",
        "sens_csv": G.replace("resolution: [32, 24]}", "resolution: [32, 24], sensitivities: cam.csv}"),
        "sens_int": G.replace("resolution: [32, 24]}", "resolution: [32, 24], sensitivities: 5}"),
        "qe_big": G.replace("resolution: [32, 24]}", "resolution: [32, 24], quantum_efficiency: 1.5}"),
        "adc_bits_0": G.replace("resolution: [32, 24]}", "resolution: [32, 24], adc_bits: 0}"),
        "iso_neg": G.replace("resolution: [32, 24]}", "resolution: [32, 24], iso: -100}"),
        "gain_null": G.replace("resolution: [32, 24]}", "resolution: [32, 24], gain_dn_per_e: null}"),
        "noise_int": G.replace("resolution: [32, 24]}", "resolution: [32, 24], noise: 1}"),
        "cfa_bad": G.replace("resolution: [32, 24]}", "resolution: [32, 24], cfa: RGBG}"),
        "motion_angular_big": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  motion: {angular_velocity_deg_s: [0, 2e6, 0]}"
        ),
        "motion_to_missing": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  motion: {to: {position: [0,0,0]}}"
        ),
        "shutter_rolling_neg": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  shutter: {type: rolling, readout_s: -1}"
        ),
        "shutter_big": G.replace(
            "  f_number: 2.0", "  f_number: 2.0\n  shutter: {type: rolling, readout_s: 4000}"
        ),
        "shutter_type": G.replace("  f_number: 2.0", "  f_number: 2.0\n  shutter: {type: leaf}"),
        "lens_wl": G.replace("  f_number: 2.0", "  f_number: 2.0\n  lens: {reference_wavelength_nm: 200}"),
        "lens_surfaces_str": G.replace("  f_number: 2.0", "  f_number: 2.0\n  lens: {surfaces: [x]}"),
        "lens_surfaces_intkey": G.replace("  f_number: 2.0", "  f_number: 2.0\n  lens: {surfaces: [{1: 2}]}"),
        "xml_params": G + "mitsuba_scene: {file: xml/cornell_box.xml, parameters: {spp: [1]}}\n",
        "xml_params_ok": G
        + "mitsuba_scene: {file: xml/cornell_box.xml, parameters: {spp: 4, x: 1.5, y: s}}\n",
        "xml_params_bool": G + "mitsuba_scene: {file: xml/cornell_box.xml, parameters: {spp: true}}\n",
        "xml_params_intkey": G + "mitsuba_scene: {file: xml/cornell_box.xml, parameters: {1: 2}}\n",
        "xml_unit_neg": G + "mitsuba_scene: {file: xml/cornell_box.xml, unit_m: -1}\n",
        "xml_missing_file": G + "mitsuba_scene: {unit_m: 1}\n",
        "intr_missing": G.replace("model: thin_lens", "model: pinhole")
        .replace("  f_number: 2.0\n", "")
        .replace("  focus_distance_m: 2.0\n", "")
        + "",
        "many_bad": G.replace(
            "  - {type: sphere, center: [0, 0, 3], radius: 0.2, emission: 1.0}",
            "\n".join("  - {type: sphere, center: [0, 0, x], radius: -1}" for _ in range(500)),
        ),
        "many_bad_floats": G.replace("center: [0, 0, 3]", "center: [" + ", ".join(["x"] * 3000) + "]"),
    }
    for k, v in probes.items():
        add(f"probe:{k}", v)
    print(f"{len(SCENES)} scenes, {n_tests} from tests, {len(out)} in all", file=sys.stderr)
    print(f"{len(SCENES)} scenes, {n_tests} from tests, {len(out)} in all", file=sys.stderr)
    return out


def sample(corpus: list[dict], n: int) -> list[dict]:
    """Every variant that is not a mutation, then ``n`` mutations drawn with a fixed seed."""
    mutations = [v for v in corpus if v["id"].startswith(("mut:", "setmut:"))]
    rest = [v for v in corpus if not v["id"].startswith(("mut:", "setmut:"))]
    if n <= 0 or n >= len(mutations):
        return rest + mutations
    return rest + random.Random(7).sample(mutations, n)


def run_corpus(corpus: list[dict], workdir: Path, assets: Path) -> dict:
    """Each variant through ``lenssim info`` of the ``lenssim`` on ``sys.path``."""
    work = workdir / "work"
    work.mkdir(parents=True, exist_ok=True)
    for sub in ("meshes", "textures", "xml"):
        link = work / sub
        if not link.exists():
            link.symlink_to(assets / sub)
    os.chdir(work)
    from lenssim.cli import main
    from lenssim.scene import schema
    from lenssim.scene.loader import load_scene

    print("schema from", schema.__file__, file=sys.stderr)
    path = str(work / "scene.yaml")
    res, t_load = {}, []
    for i, v in enumerate(corpus):
        Path(path).write_text(v["text"])
        sets = [
            x
            for o in v["overrides"]
            for x in (("--unset", o[len("--unset ") :]) if o.startswith("--unset ") else ("--set", o))
        ]
        out, err = io.StringIO(), io.StringIO()
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                rc = main(["info", path, *sets])
        except BaseException as exc:  # a crash is a result to compare, not the end of the run
            rc = f"EXC {type(exc).__name__}: {exc}"[:300]
        lines = err.getvalue().strip().splitlines()
        rec = {"rc": rc, "err": lines[-1] if lines else "", "nerr": len(lines)}
        if rc == 0:
            try:
                t0 = time.perf_counter()
                ls = load_scene(path, v["overrides"])
                t_load.append(time.perf_counter() - t0)
                rec["json"] = json.dumps(ls.scene.model_dump(mode="json"), sort_keys=False)
                rec["unset"] = repr(ls.scene.model_dump(mode="python", exclude_unset=True))
                rec["pickle_ok"] = pickle.loads(pickle.dumps(ls.scene)) == ls.scene
            except BaseException as exc:
                rec["load_exc"] = f"{type(exc).__name__}: {exc}"[:300]
        res[f"{i}:{v['id']}"] = rec
        if i % 2000 == 0:
            print(i, file=sys.stderr)
    median = sorted(t_load)[len(t_load) // 2] * 1e3 if t_load else float("nan")
    print(f"done {len(res)}, median load {median:.2f} ms", file=sys.stderr)
    return res


def compare(old: dict, new: dict, show: int = 30) -> dict:
    """Print and return the number of variants differing in each recorded field."""
    if old.keys() != new.keys():
        raise SystemExit("the two runs used different corpora")
    diff = collections.defaultdict(list)
    for k in old:
        o, n = old[k], new[k]
        for f in FIELDS:
            if o.get(f) != n.get(f):
                diff[f].append(k)
        if n.get("pickle_ok") is False:
            diff["pickle"].append(k)
    valid = sum(1 for v in old.values() if v["rc"] == 0)
    print(f"variants {len(old)}, valid (old) {valid}, invalid {len(old) - valid}")
    counts = {f: len(v) for f, v in diff.items()}
    print("differing, by field:", counts)
    keys = sorted({k for v in diff.values() for k in v})
    print("differing variants:", len(keys))
    for k in keys[:show]:
        print("==", k)
        for f in FIELDS:
            if old[k].get(f) != new[k].get(f):
                print(f"  old {f}: {str(old[k].get(f))[:300]}")
                print(f"  new {f}: {str(new[k].get(f))[:300]}")
    return {"variants": len(old), "valid": valid, "differing": len(keys), **counts}


def _run_tree(tree: Path, corpus: Path, assets: Path, out: Path, n: int) -> None:
    # a fresh interpreter with the tree first on the path: each tree's own lenssim
    env = {**os.environ, "PYTHONPATH": str(tree.resolve())}
    cmd = [sys.executable, __file__, "run", "--tree", str(tree), "--corpus", str(corpus)]
    cmd += ["--assets", str(assets), "--out", str(out), "--sample", str(n), "--in-process"]
    subprocess.run(cmd, env=env, check=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="make the corpus from the old tree")
    b.add_argument("--old-tree", type=Path, required=True)
    b.add_argument("--out", type=Path, required=True)
    r = sub.add_parser("run", help="run the corpus through one tree")
    r.add_argument("--tree", type=Path, required=True)
    r.add_argument("--corpus", type=Path, required=True)
    r.add_argument("--assets", type=Path, required=True, help="a scenes/ folder (meshes, textures, xml)")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--sample", type=int, default=12000)
    r.add_argument("--in-process", action="store_true", help=argparse.SUPPRESS)
    c = sub.add_parser("compare", help="compare two runs")
    c.add_argument("old", type=Path)
    c.add_argument("new", type=Path)
    c.add_argument("--show", type=int, default=30)
    a = sub.add_parser("all", help="build, run both trees, compare")
    a.add_argument("--old-tree", type=Path, required=True)
    a.add_argument("--new-tree", type=Path, required=True)
    a.add_argument("--workdir", type=Path, required=True)
    a.add_argument("--sample", type=int, default=12000)
    a.add_argument("--show", type=int, default=30)
    args = ap.parse_args(argv)
    if args.cmd == "build":
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(build_corpus(args.old_tree.resolve())))
    elif args.cmd == "run":
        if not args.in_process:
            _run_tree(
                args.tree, args.corpus.resolve(), args.assets.resolve(), args.out.resolve(), args.sample
            )
            return 0
        corpus = sample(json.loads(args.corpus.read_text()), args.sample)
        res = run_corpus(corpus, args.out.parent, args.assets)
        args.out.write_text(json.dumps(res))
    elif args.cmd == "compare":
        compare(json.loads(args.old.read_text()), json.loads(args.new.read_text()), args.show)
    else:
        w = args.workdir.resolve()
        w.mkdir(parents=True, exist_ok=True)
        corpus = w / "corpus.json"
        corpus.write_text(json.dumps(build_corpus(args.old_tree.resolve())))
        assets = args.old_tree.resolve() / "scenes"
        for tree, name in ((args.old_tree, "old.json"), (args.new_tree, "new.json")):
            _run_tree(tree, corpus, assets, w / name, args.sample)
        compare(json.loads((w / "old.json").read_text()), json.loads((w / "new.json").read_text()), args.show)
    return 0


if __name__ == "__main__":
    sys.exit(main())
