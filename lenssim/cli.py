"""``lenssim render``, ``info``, ``calibrate`` and ``figure``: argument parsing and printing only."""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import warnings
from pathlib import Path

from lenssim.units import UM_PER_MM

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143  # 128 + SIGTERM


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``lenssim render: error: ...; see lenssim render --help``
    (argparse's default prints the whole usage block first), exit status 2 as before."""

    def error(self, message: str):
        message = " ".join(message.split())
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}; see {self.prog} --help\n")


def warning_line(message, category, filename, lineno, line=None) -> str:
    """A warning as the command prints it: its message alone, one line (``lenssim: ...``), not
    Python's ``FILE:LINE: UserWarning: ...`` and source line (a :data:`warnings.formatwarning`)."""
    return f"{message}\n"


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="lenssim",
        description="Physically based image formation: render a YAML scene through a physical camera.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    # -q / -v on every subcommand.
    verbosity = argparse.ArgumentParser(add_help=False)
    loud = verbosity.add_mutually_exclusive_group()
    loud.add_argument("-q", "--quiet", action="store_true", help="print nothing on success (no progress)")
    loud.add_argument("-v", "--verbose", action="store_true", help="print more: timings, measured values")
    common = argparse.ArgumentParser(add_help=False, parents=[verbosity])
    common.add_argument("scene", help="scene file (YAML)")
    common.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        help="override a scene key (value typed as in YAML), e.g. --set camera.f_number=4; repeatable",
    )
    common.add_argument(
        "--unset",
        dest="overrides",
        action="append",
        type=_unset,
        metavar="KEY.PATH",
        help="remove a scene key or list entry, e.g. --unset camera.aperture_diameter_mm, --unset "
        "lights[0]; repeatable, applied in order with --set",
    )
    r = sub.add_parser("render", parents=[common], help="render the scene into an output folder")
    r.add_argument("-o", "--output", metavar="DIR", help="output folder (default: renders/<name>/)")
    r.add_argument("--variant", help="Mitsuba variant, overriding render.variant")
    r.add_argument(
        "--tiles",
        type=int,
        metavar="N",
        help="render in N row bands, with --jobs or --dask: the untiled image bit for bit in the JIT "
        "variants with the independent sampler; elsewhere crop windows with their own seeds, an image "
        "that depends on N (a warning says so; meta.json -> tiles; docs/sweeps.md)",
    )
    r.add_argument("--jobs", type=int, metavar="N", help="worker processes for --tiles (default 1)")
    r.add_argument("--dask", metavar="ADDRESS", help="render the --tiles bands on this Dask scheduler")
    i = sub.add_parser("info", parents=[common], help="print derived camera quantities; no rendering")
    i.add_argument("--json", action="store_true", help="print as JSON")
    c = sub.add_parser(
        "calibrate",
        parents=[common],
        help="render seeded views of the scene's checkerboard and calibrate with OpenCV",
    )
    c.add_argument(
        "-o", "--output", metavar="DIR", help="output folder (default: renders/<name>_calibration/)"
    )
    c.add_argument("--views", type=int, default=16, help="number of views (default 16)")
    c.add_argument("--seed", type=int, default=0, help="seed of the pose generator (default 0)")
    c.add_argument(
        "--tilt-deg",
        type=float,
        nargs=2,
        metavar=("MIN", "MAX"),
        default=(15.0, 45.0),
        help="range of the board's tilt from facing the camera, degrees (default 15 45)",
    )
    c.add_argument(
        "--distance-m",
        type=float,
        nargs=2,
        metavar=("MIN", "MAX"),
        help="range of camera distances, metres (default: the board spans 45-80 %% of the width)",
    )
    c.add_argument("--variant", help="Mitsuba variant, overriding render.variant")
    f = sub.add_parser(
        "figure", parents=[verbosity], help="make a lecture figure (lenssim figure --list names them)"
    )
    f.add_argument("name", nargs="?", help="figure name (see --list)")
    f.add_argument("--list", action="store_true", help="list the figures, available or why not")
    f.add_argument("--all", action="store_true", help="make every available figure")
    f.add_argument("-o", "--output", metavar="DIR", default="figures", help="output folder (figures/)")
    f.add_argument("--format", choices=("png", "pdf", "svg"), default="png", help="file format (default png)")
    f.add_argument(
        "--quality", choices=("test", "draft", "final"), default="draft", help="draft (default) or final"
    )
    f.add_argument(
        "--png-exposure",
        metavar="auto|shared|SCALE",
        help="display exposure of a figure's images: one scale for a series (shared, the default for "
        "series), each its own (auto), or a number",
    )
    f.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        help="override a key of every scene the figure renders; repeatable",
    )
    s = sub.add_parser(
        "sweep",
        parents=[common],
        help="render the scene over a grid of --set values (1,2,4 or 0.5:4:8 or log:1.4:16:7)",
    )
    s.add_argument("-o", "--output", metavar="DIR", help="sweep folder (default: renders/<name>-sweep/)")
    s.add_argument("--variant", help="Mitsuba variant, overriding render.variant")
    s.add_argument(
        "--png-exposure",
        default="shared",
        metavar="auto|shared|SCALE",
        help="preview exposure: one scale for every step (shared, the default), each its own (auto), "
        "or a number",
    )
    s.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    s.add_argument(
        "--dask", metavar="ADDRESS", help="run the steps on this Dask scheduler (dask.distributed)"
    )
    v = sub.add_parser(
        "validate",
        parents=[verbosity],
        help="run every analytic-vs-render check and write report.md, report.html, report.json",
    )
    v.add_argument("--quick", action="store_true", help="each check's quick settings (under 2 minutes)")
    v.add_argument("-o", "--output", metavar="DIR", help="report folder (default: renders/validation/)")
    v.add_argument(
        "--only", action="append", metavar="NAME", help="run only this check (or name prefix); repeatable"
    )
    v.add_argument("--list", action="store_true", help="list the registered checks and exit")
    v.add_argument("--variant", help="Mitsuba variant (default: llvm_ad_rgb, else the best available)")
    return p


def _spp_rounding_error() -> type:
    """The renderer's SppRoundingError (imported only when an exception is being matched)."""
    from lenssim.rendering.renderer import SppRoundingError

    return SppRoundingError


def _render_tiled(args, loaded):
    """``lenssim render --tiles N [--jobs N | --dask ADDRESS]`` (:func:`lenssim.tiles.render_tiled`)."""
    from lenssim import tiles
    from lenssim.scene.loader import SceneError

    if args.dask is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise SceneError(
                args.scene, 1, "--dask", "needs dask.distributed (pip install 'lenssim[dask]')"
            ) from None
    client, close = None, lambda: None
    if args.dask is not None:  # connected (5 s timeout) before anything renders
        try:
            client, close = tiles.dask_client(args.dask)
        except tiles.DaskAddressError as exc:
            raise SceneError(args.scene, 1, "--dask", str(exc)) from None
    try:
        return tiles.render_tiled(loaded, args.tiles, variant=args.variant, jobs=args.jobs or 1, dask=client)
    except ValueError as exc:  # a scene that cannot be tiled (moving objects)
        raise SceneError(args.scene, 1, "--tiles", str(exc)) from None
    finally:
        close()


def _tiles_problem(args, loaded) -> str | None:
    """What is wrong with ``render``'s --tiles, --jobs and --dask, or None (checked before rendering)."""
    if args.tiles is None:
        if args.jobs is not None:
            return f"--jobs: got {args.jobs} without --tiles; it sets the worker processes of --tiles N"
        if args.dask is not None:
            return "--dask: given without --tiles; it renders the bands of --tiles N"
        return None
    if args.tiles < 1:
        return f"--tiles: got {args.tiles}; expected at least 1"
    rows = loaded.geometry().resolution[1]
    if args.tiles > rows:
        return f"--tiles: got {args.tiles}; expected at most {rows} (the image's rows)"
    if args.jobs is not None and args.jobs < 1:
        return f"--jobs: got {args.jobs}; expected at least 1"
    if loaded.scene.render.aovs and (args.tiles > 1 or args.dask is not None):
        return "--tiles: render.aovs (aovs.exr) is not written by a tiled render; render without --tiles"
    return _dask_problem(args.dask)


def _dask_problem(address) -> str | None:
    """A malformed --dask address (the form only; :func:`lenssim.tiles.dask_client` connects)."""
    if address is None:
        return None
    from lenssim.tiles import DaskAddressError, dask_client_kwargs

    try:
        dask_client_kwargs(address)
    except DaskAddressError as exc:
        return f"--dask: {exc}"
    return None


def _unset(key: str) -> str:
    from lenssim.scene.loader import unset_spec

    return unset_spec(key)


def _sweep(args) -> int:
    """``lenssim sweep``: parsing and printing; the sweep is :func:`lenssim.sweep.run`."""
    from lenssim import sweep
    from lenssim.io.atomic import OutputDirError
    from lenssim.rendering.variant import VariantError
    from lenssim.scene.loader import UNSET_PREFIX, SceneError

    where = f"{args.scene}:1"
    if args.jobs < 1:
        print(f"{where}: --jobs: got {args.jobs}; expected at least 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.dask is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            print(f"{where}: --dask: needs dask.distributed (pip install 'lenssim[dask]')", file=sys.stderr)
            return EXIT_BAD_INPUT
        problem = _dask_problem(args.dask)
        if problem:
            print(f"{where}: {problem}", file=sys.stderr)
            return EXIT_BAD_INPUT
    # --set and --unset in the order given (sweep.run applies them so, as render does)
    if all(o.startswith(UNSET_PREFIX) for o in args.overrides):
        print(f"{where}: --set: a sweep needs at least one --set KEY=VALUES", file=sys.stderr)
        return EXIT_BAD_INPUT

    def progress(i, n, step):
        if not args.quiet:
            params = ", ".join(f"{k}={v}" for k, v in step.params.items())
            print(
                f"step {i + 1}/{n} {step.name}: {params} ({step.seconds:.2f} s, "
                f"{step.kernels.get('compiled', 0)} compiled)",
                flush=True,
            )

    client, close = None, lambda: None
    if args.dask is not None:  # connected (5 s timeout) before anything renders
        from lenssim.tiles import DaskAddressError, dask_client

        try:
            client, close = dask_client(args.dask)
        except DaskAddressError as exc:
            print(f"{where}: --dask: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    try:
        result = sweep.run(
            args.scene,
            args.overrides,
            args.output,
            png_exposure=args.png_exposure,
            variant=args.variant,
            jobs=args.jobs,
            dask=client,
            write=True,
            progress=progress,
        )
    except SceneError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_BAD_INPUT
    except VariantError as exc:
        print(f"{where}: {'--variant' if args.variant else 'render.variant'}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except _spp_rounding_error() as exc:
        print(str(exc), file=sys.stderr)  # located at render.spp's line or --set
        return EXIT_BAD_INPUT
    except OutputDirError as exc:
        print(f"{where}: -o: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        close()
    if not args.quiet:
        c = result.index["compiles"]
        print(
            f"{result.out_dir / 'index.json'}, {result.out_dir / 'sheet.png'}  ({len(result.steps)} steps, "
            f"{c['distinct_kernels']} distinct kernels, {c['compiled']} compiled, "
            f"{c['scene_loads']} scene loads)"
        )
    return 0


def _figure(args) -> int:
    """``lenssim figure``: parsing and printing; the figures are in :mod:`lenssim.figures`."""
    import shlex

    from lenssim import figures
    from lenssim.scene.loader import SceneError

    if args.list and (args.all or args.name is not None):
        print("lenssim figure: give one NAME, --all or --list", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.list:
        width = max(len(n) for n in figures.FIGURES)
        for name, spec in figures.FIGURES.items():
            state = "available" if spec.func is not None else f"unavailable: {spec.unavailable}"
            print(f"{name:<{width}}  {spec.summary}  [{state}]")
        return 0
    if args.png_exposure is not None:
        from lenssim.figures._base import parse_png_exposure

        try:
            parse_png_exposure(args.png_exposure)
        except ValueError as exc:
            print(f"lenssim figure: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.all == (args.name is not None):
        print("lenssim figure: give one NAME, --all or --list", file=sys.stderr)
        return EXIT_BAD_INPUT
    names = figures.available() if args.all else [args.name]
    if not args.all:
        if args.name not in figures.FIGURES:
            hint = figures.nearest(args.name)
            print(
                f"lenssim figure: unknown figure {args.name!r}; did you mean {hint!r}? (see --list)",
                file=sys.stderr,
            )
            return EXIT_BAD_INPUT
        spec = figures.FIGURES[args.name]
        if spec.func is None:
            print(f"lenssim figure: {args.name} is unavailable: {spec.unavailable}", file=sys.stderr)
            return EXIT_BAD_INPUT
    try:
        figures.check_targets(names, args.output, args.format)
    except figures.FigureOutputError as exc:
        print(f"lenssim figure: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    bar = None
    if len(names) > 1:
        from lenssim.progress import Progress

        bar = Progress(len(names), "figures", enabled=not args.quiet)
    for name in names:
        parts = ["lenssim", "figure", name, "--quality", args.quality, "--format", args.format]
        if args.png_exposure is not None:
            parts += ["--png-exposure", args.png_exposure]
        for o in args.overrides:
            parts += ["--set", o]
        try:
            with warnings.catch_warnings():  # a warning is one line, as in render
                warnings.formatwarning = lambda msg, *a, **k: f"{msg}\n"
                path, sidecar, fig = figures.write(
                    name,
                    args.output,
                    args.format,
                    quality=args.quality,
                    overrides=args.overrides,
                    png_exposure=args.png_exposure,
                    command=shlex.join(parts),
                )
        except SceneError as exc:
            print(str(exc), file=sys.stderr)
            return EXIT_BAD_INPUT
        except figures.FigureOutputError as exc:
            print(f"lenssim figure: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if bar is not None:
            bar.update(name)
        if not args.quiet:
            print(f"{path}  ({fig.lenssim_record['seconds']:.1f} s; command and scenes in {sidecar.name})")
        if getattr(args, "verbose", False) and fig.lenssim_record["measured"]:
            print(f"  measured: {json.dumps(fig.lenssim_record['measured'])}")
    if bar is not None:
        bar.close()
    return 0


def _fmt(x, nd=4) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.{nd}g}" if isinstance(x, float) else str(x)


def _print_info(info: dict) -> None:
    K = info["K"]
    print(f"model               {info['model']} ({info['radiometry']})")
    print(
        f"resolution          {info['resolution'][0]} x {info['resolution'][1]} px, "
        f"pitch {info['pixel_pitch_mm'] * UM_PER_MM:.4g} um, sensor "
        f"{info['sensor_size_mm'][0]:.4g} x {info['sensor_size_mm'][1]:.4g} mm"
    )
    print(
        "K                   "
        + "\n                    ".join("[" + ", ".join(f"{v:10.4f}" for v in row) + "]" for row in K)
    )
    print(f"fov                 {info['fov_deg']['x']:.4f} x {info['fov_deg']['y']:.4f} deg")
    circle = info.get("fisheye_image_circle")
    if circle:
        edge = circle["theta_d_edge_rad"]
        print(
            f"image circle        r = {circle['radius_px'][0]:.4g} x {circle['radius_px'][1]:.4g} px "
            f"(θ_d(90°) = {circle['theta_d_90deg_rad']:.4g}); the frame reaches θ_d = {edge[0]:.4g} x "
            f"{edge[1]:.4g} at its edges, {circle['theta_d_corner_rad']:.4g} at the corner"
            + (": film beyond the circle gets no light" if circle["frame_beyond_circle"] else "")
        )
    print(f"focal length        {_fmt(info['focal_length_mm'])} mm")
    print(f"image distance      {info['image_distance_mm']:.5g} mm")
    print(f"f-number            {_fmt(info['f_number'])}")
    print(f"focus distance      {_fmt(info['focus_distance_m'])} m")
    print(f"aperture diameter   {info['aperture_diameter_mm']:.5g} mm")
    lens = info.get("lens")
    if lens:
        enp, exp = lens["entrance_pupil"], lens["exit_pupil"]
        print(
            f"lens                {lens['name']}: EFL {lens['efl_mm']:.5g} mm, BFL {lens['bfl_mm']:.5g} mm, "
            f"f/{lens['f_number']:.4g} (working f/{lens['working_f_number']:.4g}), "
            f"track {lens['total_track_mm']:.5g} mm, sensor {lens['sensor_distance_mm']:.5g} mm behind "
            f"the last vertex (at {lens['reference_wavelength_nm']:g} nm)"
        )
        print(
            f"pupils              entrance {enp['diameter_mm']:.5g} mm at {enp['position_mm']:.5g} mm "
            f"(from the first vertex), exit {exp['diameter_mm']:.5g} mm at {exp['position_mm']:.5g} mm "
            "(from the last)"
        )
    print(
        f"hyperfocal distance {_fmt(info['hyperfocal_distance_m'])} m "
        f"(acceptable blur = 1 px = {info['coc_limit_mm'] * UM_PER_MM:.4g} um)"
    )
    ap = info["aperture"]
    if ap["blades"] or ap["mask"]:
        shape = (
            f"{ap['blades']} blades at {ap['rotation_deg']:g} deg" if ap["blades"] else f"mask {ap['mask']}"
        )
        print(
            f"aperture shape      {shape}: {ap['area_mm2']:.4g} mm^2 = {100 * ap['light_fraction']:.2f} % "
            f"of the nominal circle ({ap['light_loss_stops']:.3f} stops less light)"
        )
    for i, stop in enumerate(info["vignetting"]):
        print(
            f"front stop {i}        diameter {stop['stop_diameter_mm']:g} mm "
            f"at {stop['stop_distance_mm']:g} mm: "
            f"vignetting from {stop['onset_field_angle_deg']:.2f} deg, black beyond "
            f"{stop['black_field_angle_deg']:.2f} deg (field angle)"
        )
    dof = info["depth_of_field_m"]
    if dof is not None:
        print(f"depth of field      {_fmt(dof['near'])} m to {_fmt(dof['far'])} m")
    if info["objects"]:
        print("objects             #  type       depth_m   u_px      v_px      blur_px")
        for o in info["objects"]:
            uv = o["pixel_uv"] or [float("nan")] * 2
            print(
                f"                    {o['index']:<2} {o['type']:<10} {o['depth_m']:<9.4g} "
                f"{uv[0]:<9.2f} {uv[1]:<9.2f} {_fmt(o['coc_px'])}"
            )


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C (exit 143 instead of 130)."""


def _raise_terminated(signum, frame):
    raise _Terminated


def _stop_message(exc: KeyboardInterrupt, out: Path | None, installed: bool) -> tuple[str, int]:
    what, code = (
        ("terminated", EXIT_TERMINATED) if isinstance(exc, _Terminated) else ("interrupted", EXIT_INTERRUPTED)
    )
    if out is None:
        return f"lenssim: {what}", code
    if installed:
        return f"lenssim: {what}; the new outputs were installed in {out}", code
    return f"lenssim: {what}; {out} unchanged", code


def _render_in_thread(api, loaded, variant, progress=None):
    """Run the render in a worker thread and wait in short joins.

    Mitsuba renders a whole pass in one C++ call that releases the GIL, so the main thread keeps
    running and receives SIGINT/SIGTERM within a fraction of a second instead of at the end of
    the render. The worker cannot be stopped; the caller exits the process instead (nothing has
    been written while rendering).
    """
    box: dict = {}

    def work():
        try:
            box["result"] = api.render(loaded, variant=variant, progress=progress)
        except BaseException as exc:  # handed to the main thread
            box["error"] = exc

    worker = threading.Thread(target=work, name="lenssim-render", daemon=True)
    worker.start()
    from lenssim.io.atomic import _test_pause

    _test_pause("render")
    while worker.is_alive():
        worker.join(0.05)
    if "error" in box:
        raise box["error"]
    return box["result"]


def _saturation_line(result) -> str | None:
    sensor = getattr(result, "sensor", None)
    info = getattr(sensor, "info", None) or {}
    sat = info.get("saturation") if isinstance(info, dict) else None
    if not sat:
        return None
    return (
        f"saturation: {sat['full_well_px']} px at full well ({100 * sat['full_well_fraction']:.3g} %), "
        f"{sat['adc_max_px']} px at the ADC maximum ({100 * sat['adc_max_fraction']:.3g} %)"
    )


def _calibrate(args, loaded) -> int:
    """``lenssim calibrate``: check the arguments, run :func:`lenssim.calibration.calibrate_scene`, print."""
    from lenssim.io.atomic import OutputDirError, probe_output_dir
    from lenssim.scene.loader import SceneError

    where = f"{args.scene}:1"
    lo, hi = args.tilt_deg
    problem = None
    from lenssim.calibration import MAX_VIEWS

    if args.views < 3:
        problem = f"--views: got {args.views}; expected at least 3 views (Zhang's method needs 3)"
    elif args.views > MAX_VIEWS:
        problem = f"--views: got {args.views}; expected at most {MAX_VIEWS} (each view is a full render)"
    elif not 0 <= lo <= hi < 80:
        problem = f"--tilt-deg: got {lo:g} {hi:g}; expected 0 <= MIN <= MAX < 80 degrees"
    elif args.distance_m is not None and not (0 < args.distance_m[0] <= args.distance_m[1] < float("inf")):
        problem = (
            f"--distance-m: got {args.distance_m[0]:g} {args.distance_m[1]:g}; "
            "expected finite 0 < MIN <= MAX metres"
        )
    if problem:
        print(f"{where}: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        from lenssim import calibration

        calibration._cv2()
    except ImportError as exc:
        print(f"lenssim: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        calibration.board_from_scene(loaded)
    except SceneError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_BAD_INPUT
    out = Path(args.output if args.output is not None else f"renders/{loaded.name}_calibration")
    try:
        probe_output_dir(out)
    except OutputDirError as exc:
        print(f"{where}: -o: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT

    def progress(i, n, view):
        if not args.quiet:
            found = "corners found" if view["used"] else "corners NOT found (view left out)"
            print(
                f"view {i + 1:2d}/{n}: tilt {view['tilt_deg']:5.1f} deg, "
                f"distance {view['distance_m']:.3f} m, {found}",
                flush=True,
            )

    from lenssim.rendering.variant import VariantError

    try:
        result = calibration.calibrate_scene(
            loaded,
            n_views=args.views,
            tilt_deg=(lo, hi),
            distance_m=tuple(args.distance_m) if args.distance_m is not None else None,
            seed=args.seed,
            variant=args.variant,
            progress=progress,
        )
    except (SceneError, VariantError, ValueError) as exc:
        print(str(exc) if isinstance(exc, SceneError) else f"{where}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        calibration.write_calibration(result, out, calibration.board_from_scene(loaded).pattern_size)
    except OutputDirError as exc:
        print(f"{where}: -o: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not args.quiet:
        _print_calibration(result, out)
    return 0


def _print_calibration(result, out: Path) -> None:
    e = result.errors
    names = ("fx", "fy", "cx", "cy")
    true = (result.K_true[0, 0], result.K_true[1, 1], result.K_true[0, 2], result.K_true[1, 2])
    est = (result.K[0, 0], result.K[1, 1], result.K[0, 2], result.K[1, 2])
    print("                    true        estimated   error")
    for name, t, v in zip(names, true, est, strict=True):
        err = f"{100 * e[name + '_rel']:+.3f} %" if name in ("fx", "fy") else f"{e[name + '_px']:+.3f} px"
        print(f"{name:<19} {t:<11.4f} {v:<11.4f} {err}")
    from lenssim.calibration import DIST_NAMES

    for k, (t, v) in enumerate(zip(result.dist_true, result.dist, strict=True)):
        if t == 0 and v == 0:
            continue
        rel = f" ({100 * e[DIST_NAMES[k] + '_rel']:+.2f} %)" if t != 0 else ""
        print(f"{DIST_NAMES[k]:<19} {t:<11.5g} {v:<11.5g} {v - t:+.2e}{rel}")
    used = [v for v in result.views if v["used"]]
    per_view = ", ".join(f"{v['reprojection_rms_px']:.3f}" for v in used)
    print(f"RMS reprojection    {result.rms_px:.4f} px over {len(used)} of {len(result.views)} views")
    print(f"per-view RMS (px)   {per_view}")
    print(f"{out / 'calibration.json'}, {out / 'corners.png'}")


class _StopNow(BaseException):
    """A render interrupted while rendering: the render thread cannot be stopped, so the console
    entry leaves the process at once; an in-process caller gets the exit status back."""

    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


def main(argv: list[str] | None = None, *, exit_process: bool = False) -> int:
    """Run the command line; returns the exit status (0 ok, 2 bad input, 130/143 interrupted).

    A render interrupted by SIGINT or SIGTERM while rendering (nothing has been written yet)
    returns 130/143 at once, leaving the render thread to finish in the background; with
    ``exit_process`` (the ``lenssim`` command) the process exits right away instead
    (:func:`os._exit`, since that thread cannot be stopped). A notebook or test that calls
    ``main`` keeps its process.
    """
    args = _parser().parse_args(argv)
    quiet_env = os.environ.get("LENSSIM_QUIET")  # -q silences Mitsuba's log (rendering.renderer)
    if getattr(args, "quiet", False):
        os.environ["LENSSIM_QUIET"] = "1"
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        # A warning is its one `lenssim: ...` line, in every command (sweep and calibrate
        # render too; their warnings came out as Python's two-line `FILE:LINE: UserWarning`).
        with warnings.catch_warnings():
            warnings.formatwarning = warning_line
            return _main(args)
    except _StopNow as stop:
        if exit_process:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(stop.code)
        return stop.code
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        if quiet_env is None:
            os.environ.pop("LENSSIM_QUIET", None)
        else:
            os.environ["LENSSIM_QUIET"] = quiet_env


def _validate(args) -> int:
    """``lenssim validate``: run the registry's checks, write the report, exit 1 if any failed
    (checks that did not run for a missing optional dependency are reported, not failures)."""
    import time

    from lenssim.validation import registry, report

    checks = registry.discover()
    if args.list:
        for name, check in checks.items():
            print(f"{name:<36} {check.area}: {check.quantity}")
        return 0
    try:
        names = report.select(args.only)
    except KeyError as exc:
        print(f"lenssim validate: {exc.args[0]}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from lenssim.io.atomic import OutputDirError, probe_output_dir

    out = Path(args.output if args.output is not None else "renders/validation")
    try:
        probe_output_dir(out, files="report.md, report.html and report.json")
    except OutputDirError as exc:
        print(f"lenssim validate: -o: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.variant is not None:
        from lenssim.scene.checks import check_variant

        problem = check_variant(args.variant)
        if problem:
            print(f"lenssim validate: --variant: {problem}", file=sys.stderr)
            return EXIT_BAD_INPUT
    from lenssim.progress import Progress

    variant = report.default_variant(args.variant)
    render = report.make_renderer(variant)
    bar = Progress(len(names), "checks", enabled=not args.quiet)

    def on_result(result):
        if args.verbose:
            for line in result.lines:
                bar.write(f"  {result.check.name}: {line}")
        if result.not_run and not args.quiet:
            bar.write(f"NOT RUN {result.check.name}: {result.not_run}")
        elif not result.passed and not args.quiet:
            bad = result.error or next(r.quantity for r in result.records if not r.passed)
            bar.write(f"FAIL {result.check.name}: {bad}")

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.formatwarning = lambda msg, *a, **k: f"{msg}\n"
        results = report.run_checks(render, args.quick, args.only, progress=bar, on_result=on_result)
    bar.close()
    seconds = time.perf_counter() - t0
    argv = ["lenssim", "validate"] + (["--quick"] if args.quick else [])
    argv += [f"--only {n}" for n in args.only or []]
    from lenssim.api import versions

    data = report.report_data(
        results,
        quick=args.quick,
        seconds=seconds,
        variant=variant,
        versions=versions(),
        command=" ".join(argv),
    )
    try:
        report.write_report(data, out)
    except OutputDirError as exc:
        print(f"lenssim validate: -o: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not args.quiet or not data["passed"] or data["n_not_run"]:
        print(
            f"validation: {data['n_checks']} checks, {report.verdict(data)} in {seconds:.1f} s ({variant}); "
            f"{out / 'report.html'}, {out / 'report.md'}, {out / 'report.json'}",
            file=sys.stdout if data["passed"] else sys.stderr,
        )
    return 0 if data["passed"] else 1


def _render_progress(args):
    """A progress callback for a render's passes: a bar (or plain lines) from the first finished
    pass on, when there is more than one; None with -q."""
    if args.quiet:
        return None
    from lenssim.progress import Progress

    box: dict = {}

    def progress(done: int, total: int) -> None:
        if total <= 1:
            return
        if "bar" not in box:
            box["bar"] = Progress(total, "passes")
        box["bar"].callback(done, total)
        if done >= total:
            box["bar"].close()

    return progress


def _main(args) -> int:
    if args.command == "figure":
        return _figure(args)
    if args.command == "validate":
        return _validate(args)
    if args.command == "sweep":
        return _sweep(args)
    from lenssim.scene.loader import SceneError, load_scene

    try:
        loaded = load_scene(args.scene, args.overrides)
    except SceneError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_BAD_INPUT

    from lenssim import api

    if getattr(args, "variant", None) is not None:
        from lenssim.scene.checks import check_variant

        problem = check_variant(args.variant)
        if problem:
            print(f"{args.scene}:1: --variant: {problem}", file=sys.stderr)
            return EXIT_BAD_INPUT

    if args.command == "info":
        info = api.scene_info(loaded)
        if args.quiet:
            return 0  # the scene loaded and its checks passed
        if args.json:
            from lenssim.io import to_jsonable

            print(json.dumps(to_jsonable(info), indent=2))
        else:
            _print_info(info)
        return 0

    if args.command == "calibrate":
        return _calibrate(args, loaded)

    from lenssim.io.atomic import OutputDirError, probe_output_dir

    problem = _tiles_problem(args, loaded)
    if problem:
        print(f"{args.scene}:1: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    out = Path(args.output if args.output is not None else f"renders/{loaded.name}")
    try:
        probe_output_dir(out)  # refused before rendering, stale staging folders cleaned
    except OutputDirError as exc:
        print(f"{args.scene}:1: -o: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT

    with warnings.catch_warnings():
        warnings.formatwarning = lambda msg, *a, **k: f"{msg}\n"
        from lenssim.rendering.variant import VariantError

        try:
            if args.tiles is not None and (args.tiles > 1 or args.dask is not None):
                result = _render_tiled(args, loaded)
                from lenssim.tiles import fallback_warning

                line = fallback_warning(result.tiles)
                if line and not args.quiet:
                    print(line, file=sys.stderr)
            else:
                result = _render_in_thread(api, loaded, args.variant, _render_progress(args))
        except VariantError as exc:  # an explicit variant this Mitsuba does not have
            where = "--variant" if args.variant else "render.variant"
            print(f"{args.scene}:1: {where}: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except _spp_rounding_error() as exc:  # checked before any pass renders
            print(str(exc), file=sys.stderr)  # located at render.spp's line or --set
            return EXIT_BAD_INPUT
        except SceneError as exc:  # found only by rendering (e.g. gray_world on a black image)
            print(str(exc), file=sys.stderr)
            return EXIT_BAD_INPUT
        except KeyboardInterrupt as exc:
            message, code = _stop_message(exc, out, installed=False)
            print(message, file=sys.stderr, flush=True)
            raise _StopNow(code) from None  # nothing was written; see main()

        from lenssim.scene.checks import non_finite_render_problem

        problem = non_finite_render_problem(result, loaded)  # NaN/inf pixels: the scene's, not -o's
        if problem is not None:
            print(str(problem), file=sys.stderr)
            return EXIT_BAD_INPUT
        installed: list[Path] = []
        try:
            api.write_outputs(result, loaded, out, on_installed=installed.append)
        except OutputDirError as exc:  # a full disk, or the folder changed while rendering
            print(f"{args.scene}:1: -o: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except KeyboardInterrupt as exc:
            message, code = _stop_message(exc, out, installed=bool(installed))
            print(message, file=sys.stderr)
            return code
    if not args.quiet:
        print(
            f"{out / 'image.exr'}  ({result.image.shape[1]}x{result.image.shape[0]}, "
            f"{result.spp} spp, {result.variant}, {result.render_seconds:.2f} s)"
        )
        line = _saturation_line(result)
        if line:
            print(line)
        if args.verbose:
            print(
                f"passes {result.passes}, render {result.render_seconds:.3f} s, "
                f"pipeline {result.pipeline_seconds:.3f} s"
            )
    return 0


def _quiet_interrupt_hooks() -> None:
    """Keep an interrupt that lands where Python cannot raise it quiet.

    A SIGINT during start-up may hit importlib's module-lock callback (a weakref callback), where
    Python prints ``Exception ignored in ...`` with a traceback through ``sys.unraisablehook``
    before our one line; a thread's KeyboardInterrupt goes to ``threading.excepthook``. Both are
    dropped for KeyboardInterrupt (our _Terminated included) and passed on otherwise.
    """
    default_unraisable, default_thread = sys.unraisablehook, threading.excepthook

    def unraisable(info):
        if not isinstance(info.exc_value, KeyboardInterrupt):
            default_unraisable(info)

    def thread_hook(args):
        if not issubclass(args.exc_type, KeyboardInterrupt):
            default_thread(args)

    sys.unraisablehook = unraisable
    threading.excepthook = thread_hook


def _interrupt_in_chain(exc: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt (our _Terminated included) in ``exc``'s __cause__/__context__ chain.

    A SIGINT or SIGTERM that lands inside a drjit custom op (Mitsuba's ``_RenderOp``) comes back
    as a RuntimeError raised from the interrupt; it is the interrupt, not an internal error.
    """
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


#: Environment the ``lenssim`` command sets for itself when the user has not (never when lenssim is
#: imported as a library). numpy's OpenBLAS starts one thread per core at import; lenssim's numpy
#: work is per-pixel arithmetic and 3×3 matrices, so the pool only competes with Mitsuba's render
#: threads: on 2 cores it cost 50–70 ms of CPU and up to 55 ms of wall per command (``lenssim
#: info`` median 0.30 → 0.23 s under load), and a 12 MP colour-matrix product ran faster on one
#: thread (docs/sweeps.md, Start-up cost).
COMMAND_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1"}


def _command_environment(environ=os.environ) -> None:
    """Apply :data:`COMMAND_ENVIRONMENT` to ``environ`` for every name the user left unset."""
    for name, value in COMMAND_ENVIRONMENT.items():
        if not environ.get(name):
            environ[name] = value


def run() -> None:  # console entry
    _command_environment()  # before numpy is imported (lenssim.cli itself imports no numpy)
    _quiet_interrupt_hooks()
    try:
        sys.exit(main(exit_process=True))
    except KeyboardInterrupt as exc:
        message, code = _stop_message(exc, None, installed=False)
        print(message, file=sys.stderr)
        sys.exit(code)
    except BrokenPipeError:
        sys.exit(1)
    except Exception as exc:
        interrupt = _interrupt_in_chain(exc)
        if interrupt is not None:
            message, code = _stop_message(interrupt, None, installed=False)
            print(message, file=sys.stderr)
            sys.exit(code)
        if os.environ.get("LENSSIM_DEBUG"):
            raise
        where = exc.__traceback__
        while where is not None and where.tb_next is not None:
            where = where.tb_next
        at = f" at {Path(where.tb_frame.f_code.co_filename).name}:{where.tb_lineno}" if where else ""
        print(
            f"lenssim: internal error: {type(exc).__name__}: {exc}{at} (please report it; "
            "LENSSIM_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        sys.exit(1)


if __name__ == "__main__":  # pragma: no cover
    run()
