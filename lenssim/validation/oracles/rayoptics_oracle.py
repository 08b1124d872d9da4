"""An independent oracle for real lens systems: rayoptics (M. J. Hayford's lens-design package).

docs/physics.md, "Real lens systems": lenssim's first-order data and real-ray trace are checked
against rayoptics, which no one here wrote. This helper

- builds a rayoptics ``OpticalModel`` from a ``LensPrescription`` (``build_model``), with every
  medium's index taken from the prescription's own ``Material`` (so the oracle checks the optics,
  not the glass data; the glass data is checked against Schott's catalogue values separately);
- or opens a ``.zmx``/``.seq``/``.roa`` file with rayoptics' own reader (``open_file_model``);
- returns rayoptics' paraxial first-order data (``first_order``) and traces single real rays
  (``trace_real_ray``).

Coordinates: millimetres, z along the axis with z = 0 at the first vertex, increasing toward the
image; rays start in object space. rayoptics writes log files (``zmx_read_lens.log``,
``cv_cmd_proc.log``) into the working directory, so every call runs inside a temporary directory.

rayoptics is in the ``test`` extra, not a runtime dependency: the validation checks reach this
module through :func:`lenssim.validation.oracles.load_rayoptics`, which reports a missing
rayoptics as "not run". Every rayoptics import here is inside a function and GUI-free (no
``rayoptics.environment``, no ``rayoptics.gui.appcmds``: they import Qt/PySide6).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lenssim.optics.prescription import REFERENCE_WAVELENGTH_NM, LensPrescription

#: Object distance rayoptics uses for an object at infinity (its own convention, mm).
OBJECT_AT_INFINITY_MM = 1.0e10


@contextlib.contextmanager
def _in_tmpdir() -> Iterator[None]:
    """Run rayoptics in a throw-away working directory (it writes log files there)."""
    old = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="rayoptics-") as tmp:
        os.chdir(tmp)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                yield
        finally:
            os.chdir(old)


def _medium(material):
    """A rayoptics/opticalglass medium whose index is lenssim's ``Material.index`` (None: air)."""
    from opticalglass.opticalmedium import OpticalMedium
    from opticalglass.spectral_lines import get_wavelength

    if material is None:
        from opticalglass.opticalmedium import Air

        return Air()

    class LenssimMedium(OpticalMedium):
        def __init__(self, mat):
            self.mat = mat

        def name(self) -> str:
            return self.mat.name

        def catalog_name(self) -> str:
            return getattr(self.mat, "catalog", "lenssim")

        def calc_rindex(self, wv_nm):
            return self.mat.index(wv_nm)

        def meas_rindex(self, wvl):
            return float(self.mat.index(get_wavelength(wvl)))

        def rindex(self, wvl):
            return float(self.mat.index(get_wavelength(wvl)))

        def transmission_data(self, thi=None):
            return np.array([300.0, 2500.0]), np.array([1.0, 1.0])

    return LenssimMedium(material)


@dataclass(frozen=True)
class FirstOrder:
    """rayoptics' paraxial first-order data at one wavelength (mm).

    ``enp_dist_mm``: entrance pupil from the first vertex; ``exp_dist_mm``: exit pupil from the last
    vertex; both positive toward the image. ``bfl_mm``: last vertex to the rear focal point.
    """

    efl_mm: float
    bfl_mm: float
    ffl_mm: float
    fno: float
    enp_dist_mm: float
    enp_diameter_mm: float
    exp_dist_mm: float
    exp_diameter_mm: float
    wavelength_nm: float


class Oracle:
    """A rayoptics model of one lens, its first-order data and a real-ray tracer."""

    def __init__(self, opm, n_surfaces: int) -> None:
        self.opm = opm
        self.n_surfaces = n_surfaces

    @property
    def seq_model(self):
        return self.opm["seq_model"]

    def first_order(self) -> FirstOrder:
        fod = self.opm["analysis_results"]["parax_data"].fod
        wvl = self.opm["optical_spec"]["wvls"].central_wvl
        return FirstOrder(
            efl_mm=float(fod.efl),
            bfl_mm=float(fod.bfl),
            ffl_mm=float(fod.ffl),
            fno=float(fod.fno),
            enp_dist_mm=float(fod.enp_dist),
            enp_diameter_mm=2.0 * float(fod.enp_radius),
            exp_dist_mm=float(fod.exp_dist),
            exp_diameter_mm=2.0 * float(fod.exp_radius),
            wavelength_nm=float(wvl),
        )

    def vertices_mm(self) -> np.ndarray:
        """z of every lens surface's vertex (the first at 0)."""
        gaps = self.seq_model.gaps[1 : self.n_surfaces]
        return np.concatenate([[0.0], np.cumsum([g.thi for g in gaps])])

    def trace_real_ray(self, start_mm, direction, wavelength_nm: float = REFERENCE_WAVELENGTH_NM):
        """Trace one real ray with rayoptics; None if it misses a surface or is totally reflected.

        Parameters
        ----------
        start_mm
            (x, y, z) in object space, z < 0 (in front of the first vertex) or 0.
        direction
            (dx, dy, dz), normalised here; dz > 0.

        Returns
        -------
        dict with ``points_mm`` (n_surfaces × 3, global coordinates: the intersection with every
        lens surface, object side first), ``directions`` (n_surfaces × 3, after each surface), and
        ``image_point_mm`` (on the image plane rayoptics' model ends with).

        Clear apertures are not enforced (rayoptics' ``check_apertures`` is off): this is a geometry
        oracle; a caller compares with its own aperture test separately.
        """
        from rayoptics.raytr import raytrace as rt
        from rayoptics.raytr.traceerror import TraceError

        p0 = np.asarray(start_mm, dtype=np.float64)
        d0 = np.asarray(direction, dtype=np.float64)
        d0 = d0 / np.linalg.norm(d0)
        if p0[2] > 0.0:
            raise ValueError("the ray must start in front of the first vertex (z <= 0)")
        import rayoptics.optical.model_constants as mc

        sm = self.seq_model
        # The object interface is replaced by the plane z = start's z (its transform to the first
        # surface a translation by −z): no 1e10 mm object distance to lose digits in.
        path = [list(step) for step in sm.path(wl=wavelength_nm)]
        path[0][mc.Tfrm] = (np.eye(3), np.array([0.0, 0.0, -float(p0[2])]))
        with _in_tmpdir():
            try:
                ray, _opl, _wvl = rt.trace_raw(
                    iter(path),
                    np.array([p0[0], p0[1], 0.0]),
                    d0,
                    wavelength_nm,
                    check_apertures=False,
                    intersect_obj=False,
                )
            except TraceError:
                return None
        z = self.vertices_mm()
        pts = np.array([ray[i][0] for i in range(1, self.n_surfaces + 1)], dtype=np.float64)
        pts[:, 2] += z
        dirs = np.array([ray[i][1] for i in range(1, self.n_surfaces + 1)], dtype=np.float64)
        img = np.array(ray[self.n_surfaces + 1][0], dtype=np.float64)
        img[2] += z[-1] + sm.gaps[self.n_surfaces].thi
        return {"points_mm": pts, "directions": dirs, "image_point_mm": img}

    def set_clear_apertures(self, lens: LensPrescription) -> None:
        """Give every lens surface the prescription's semi-diameter as its clear aperture
        (``update_model`` replaces them with the apertures of the model's own field and pupil),
        and the object and image planes none. Call after the last ``update_model``."""
        ifcs = self.seq_model.ifcs
        for ifc, s in zip(ifcs[1 : self.n_surfaces + 1], lens.surfaces, strict=True):
            ifc.set_max_aperture(float(s.semi_diameter_mm))
        for ifc in (ifcs[0], ifcs[-1]):
            ifc.set_max_aperture(1.0e12)

    def transmitted_beam_area_mm2(
        self, field_deg: float, grid: int = 96, wavelength_nm: float = REFERENCE_WAVELENGTH_NM
    ) -> float:
        """Cross-section (perpendicular to the beam) of the parallel beam from a far point
        ``field_deg`` off axis (in the y–z plane) that passes every clear aperture, traced ray by
        ray with rayoptics' own tracer (``trace_raw`` with ``check_apertures=True``).

        A square grid of ``grid`` × ``grid`` parallel rays, spaced over 1.3 × the entrance pupil's
        radius (÷ cos θ along y, where the oblique beam is widest) around the chief ray's crossing
        of the entrance-pupil plane, starts 20 mm in front of the first vertex; the area is the
        number of rays that reach the image × the cell area perpendicular to the beam. Rays that
        miss a surface or are totally reflected count as blocked. The clear apertures are the
        model's (see :meth:`set_clear_apertures` for the prescription's own).
        """
        import rayoptics.optical.model_constants as mc
        from rayoptics.raytr import raytrace as rt
        from rayoptics.raytr.traceerror import TraceError

        theta = np.radians(float(field_deg))
        d0 = np.array([0.0, np.sin(theta), np.cos(theta)])
        e1 = np.array([1.0, 0.0, 0.0])
        e2 = np.array([0.0, np.cos(theta), -np.sin(theta)])
        fo = self.first_order()
        r_ep = 0.5 * fo.enp_diameter_mm
        centre = np.array([0.0, 0.0, fo.enp_dist_mm])
        half_x = 1.3 * r_ep
        half_y = 1.3 * r_ep / max(np.cos(theta), 0.5)
        us = (np.arange(grid) + 0.5) / grid * 2.0 - 1.0
        z0 = -20.0
        sm = self.seq_model
        path = [list(step) for step in sm.path(wl=wavelength_nm)]
        path[0][mc.Tfrm] = (np.eye(3), np.array([0.0, 0.0, -z0]))
        passed = 0
        with _in_tmpdir():
            for a in us * half_x:
                for b in us * half_y:
                    p = centre + a * e1 + b * e2
                    p = p - d0 * (p[2] - z0) / d0[2]
                    try:
                        rt.trace_raw(
                            iter(path),
                            np.array([p[0], p[1], 0.0]),
                            d0,
                            wavelength_nm,
                            check_apertures=True,
                            intersect_obj=False,
                        )
                    except TraceError:
                        continue
                    passed += 1
        cell = (2.0 * half_x / grid) * (2.0 * half_y / grid)
        return passed * cell

    def chief_ray_image_height_mm(self, field_deg: float) -> float:
        """Height on the model's image plane (the paraxial focus, unless ``build_model`` was told
        otherwise) of the real chief ray of a far object ``field_deg`` off axis, aimed by rayoptics
        through the centre of the stop (``aim_chief_ray``), at the model's wavelength. Positive for a
        ray travelling toward +y in object space."""
        from rayoptics.raytr import trace

        osp = self.opm["optical_spec"]
        fov = osp["fov"]
        old = fov.value
        with _in_tmpdir():
            try:
                fov.value = float(field_deg)
                self.opm.update_model()
                fld = fov.fields[-1]
                wvl = osp["wvls"].central_wvl
                fld.aim_info = trace.aim_chief_ray(self.opm, fld, wvl)
                cr, _seg = trace.trace_chief_ray(self.opm, fld, wvl, 0.0)
                return float(cr.ray[-1][0][1])
            finally:
                fov.value = old
                self.opm.update_model()

    def distortion_percent(self, field_deg: float) -> float:
        """Real chief-ray distortion: 100 (y_real − f tan θ)/(f tan θ), y_real from
        ``chief_ray_image_height_mm`` and f the paraxial EFL (negative: barrel)."""
        ideal = self.first_order().efl_mm * np.tan(np.radians(field_deg))
        return 100.0 * (self.chief_ray_image_height_mm(field_deg) - ideal) / ideal

    def seidel(self):
        """rayoptics' third-order (Seidel) sums per surface and in total (a pandas DataFrame)."""
        from rayoptics.parax.thirdorder import compute_third_order

        with _in_tmpdir():
            return compute_third_order(self.opm)


def build_model(
    lens: LensPrescription,
    *,
    wavelength_nm: float = REFERENCE_WAVELENGTH_NM,
    field_deg: float = 1.0,
    image_distance_mm: float | None = None,
) -> Oracle:
    """A rayoptics model of ``lens`` for an object at infinity.

    The entrance pupil is sized so that the marginal ray fills the stop's semi-diameter (rayoptics
    takes the pupil as an input; lenssim takes the stop), the image plane is at the paraxial focus
    unless ``image_distance_mm`` is given.
    """
    # not rayoptics.environment: that imports rayoptics' Qt GUI (PySide6, not installed by make setup)
    from rayoptics.elem.profiles import EvenPolynomial
    from rayoptics.optical.opticalmodel import OpticalModel
    from rayoptics.raytr.opticalspec import FieldSpec, PupilSpec, WvlSpec

    with _in_tmpdir():
        opm = OpticalModel()
        opm.radius_mode = True
        sm, osp = opm["seq_model"], opm["optical_spec"]
        osp["pupil"] = PupilSpec(osp, key=["object", "epd"], value=1.0)
        osp["fov"] = FieldSpec(
            osp, key=["object", "angle"], value=field_deg, flds=[0.0, 1.0], is_relative=True
        )
        osp["wvls"] = WvlSpec([(wavelength_nm, 1.0)], ref_wl=0)
        sm.gaps[0].thi = OBJECT_AT_INFINITY_MM
        for s in lens.surfaces:
            sm.add_surface([s.radius_mm, s.thickness_mm, _medium(s.material)], sd=s.semi_diameter_mm)
            if s.conic or s.aspheric:
                coefs = [0.0, *s.aspheric]
                sm.ifcs[sm.cur_surface].profile = EvenPolynomial(r=s.radius_mm, cc=s.conic, coefs=coefs)
        sm.stop_surface = lens.stop_index() + 1
        opm.update_model()
        # the marginal ray at EPD = 1 reaches the stop at height y1: scale the pupil to fill the stop
        ax = opm["analysis_results"]["parax_data"].ax_ray
        y_stop = abs(ax[sm.stop_surface][0])
        osp["pupil"].value = lens.surfaces[lens.stop_index()].semi_diameter_mm / y_stop
        opm.update_model()
        fod = opm["analysis_results"]["parax_data"].fod
        sm.gaps[-1].thi = float(fod.bfl) if image_distance_mm is None else float(image_distance_mm)
        opm.update_model()
    return Oracle(opm, len(lens.surfaces))


def open_file_model(path: str | Path) -> Oracle:
    """rayoptics' own reading of a lens file (its ``open_model`` readers: .zmx, .seq, .roa)."""
    # the readers rayoptics.gui.appcmds.open_model dispatches to, without appcmds (it imports Qt)
    from rayoptics.codev import cmdproc
    from rayoptics.gui.roafile import open_roa
    from rayoptics.zemax import zmxread

    path = Path(path).resolve()
    read = {".zmx": zmxread.read_lens_file, ".seq": cmdproc.read_lens, ".roa": open_roa}
    with _in_tmpdir():
        opm = read[path.suffix.lower()](path)
        if isinstance(opm, tuple):
            opm = opm[0]
    n = len(opm["seq_model"].ifcs) - 2
    return Oracle(opm, n)
