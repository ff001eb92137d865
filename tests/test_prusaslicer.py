"""A real slicer takes cko's solids: PrusaSlicer's command line (``prusa-slicer --export-gcode``, no display)
slices the shell, hinged and truss ``model.stl`` and ``model.3mf`` of the example catalog's bistable layer
(``config/catalogs/example.yaml``: energy spec, n = 8, one layer) for a Prusa MK3-like printer -- the nozzle
and first layer cko's solids are made for, 0.2 mm layers, a 250 x 210 mm bed 210 mm tall -- given as options
on the command line, no profile file.

What is asserted is read from PrusaSlicer's output and the model file, not from cko:

- exit code 0 and no line beyond its progress lines (no "Empty layer between ..." warning, no error);
- the G-code (re-read here) made with the settings asked for, inside the printer, with an object extrusion on
  every layer from the first up to within one layer of the model's height (read with trimesh);
- a first layer that holds the part to the bed: the filament it lays (``E`` of the object's moves, times the
  filament's cross-section, over the layer height) covers at least the contact cko's first-layer check
  requires (``FIRST_LAYER_MIN_AREA_MM2``) -- a truss standing on its joints' spheres lays a few dots there;
- every layer prints the model's cross-section whole: each piece of the model's slice at the layer's middle
  (manifold3d) is printed as one connected piece of beads (every extruding move a bead of its ``;WIDTH:``), not
  broken up (PrusaSlicer 2.5 broke hinged webs of 0.4 mm), and none that holds a nozzle-wide disc is left
  out (it left out truss bars of 0.65 mm).

Skipped when ``prusa-slicer`` is not on PATH (``apt-get install prusa-slicer``: 2.5.0 in Debian 12),
unless ``CKO_REQUIRE_PRUSASLICER=1``, which fails instead.
"""

import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import manifold3d as m3
import numpy as np
import pytest
import shapely
import trimesh
import yaml
from shapely.geometry import LineString, Polygon
from shapely.ops import unary_union

from cko.fabrication.solid.options import FIRST_LAYER_MIN_AREA_MM2, FIRST_LAYER_MM, SolidOptions
from cko.pipeline.cli import main

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
#: The README's small example of an energy design (one bistable layer of 8 cells).
DESIGN = "bistable-layer"
#: The printer: cko's default nozzle and first layer, layers as thick as the first, a Prusa MK3's volume (mm);
#: the model's bounding box centred on the bed.
NOZZLE_MM = SolidOptions().nozzle_mm
LAYER_MM = FIRST_LAYER_MM
BED_MM = (250, 210)
HEIGHT_MM = 210
CENTRE_MM = (BED_MM[0] / 2, BED_MM[1] / 2)
PRINTER = ["--nozzle-diameter", f"{NOZZLE_MM:g}", "--layer-height", f"{LAYER_MM:g}",
           "--first-layer-height", f"{FIRST_LAYER_MM:g}",
           "--bed-shape", f"0x0,{BED_MM[0]}x0,{BED_MM[0]}x{BED_MM[1]},0x{BED_MM[1]}",
           "--max-print-height", f"{HEIGHT_MM}", "--center", f"{CENTRE_MM[0]:g},{CENTRE_MM[1]:g}"]
#: The G-code's record of the settings (its closing ``; key = value`` lines) that must be those asked for.
RECORDED = {"nozzle_diameter": f"{NOZZLE_MM:g}", "layer_height": f"{LAYER_MM:g}",
            "first_layer_height": f"{FIRST_LAYER_MM:g}", "bed_shape": PRINTER[PRINTER.index("--bed-shape") + 1],
            "support_material": "0"}
#: PrusaSlicer's progress lines (any other line is a warning or an error): the Debian build's start-up trace,
#: "NN => step" and the closing "Slicing result exported to ...".
PROGRESS = re.compile(r"\[[^]]*\] \[[^]]*\] \[trace\] +Initializing StaticPrintConfigs$|\d+ => |Slicing result exported to ")
#: Bound on one slicing run, seconds (they take 1-20 s): a hung slicer fails the test instead of hanging it.
SLICE_SECONDS = 600
#: Solid mode -> millimetres per design unit: the default scale, and the example catalog's for its truss.
SOLIDS = {"shell": 10, "hinged": 10, "truss": 40}


@pytest.fixture(scope="module")
def prusa_slicer():
    path = shutil.which("prusa-slicer")
    if path is None:
        reason = "prusa-slicer is not installed (apt-get install prusa-slicer)"
        if os.environ.get("CKO_REQUIRE_PRUSASLICER") == "1":
            pytest.fail(f"CKO_REQUIRE_PRUSASLICER=1 but {reason}")
        pytest.skip(reason)
    return path


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    """The directory holding the example's bistable layer's design.json."""
    catalog = yaml.safe_load((ROOT / "config" / "catalogs" / "example.yaml").read_text())
    spec = {k: v for k, v in catalog["designs"][DESIGN].items() if k != "fabrication"}   # options: on the CLI
    d = tmp_path_factory.mktemp("design")
    (d / "spec.yaml").write_text(yaml.safe_dump({"name": DESIGN, **spec}))
    with open(os.devnull, "w") as quiet:
        assert main(["design", str(d / "spec.yaml"), "--out", str(d / DESIGN)], out=quiet) == 0
    return d / DESIGN


@pytest.fixture(scope="module")
def fabricated(design, tmp_path_factory):
    """``fabricated(mode, scale_mm)``: ``cko fabricate`` of the design in a directory of its own (made once);
    returns (the directory, the finished process)."""
    made = {}

    def make(mode, scale_mm):
        if (mode, scale_mm) not in made:
            d = tmp_path_factory.mktemp(f"{mode}-{scale_mm:g}")
            shutil.copy(design / "design.json", d)
            r = subprocess.run([sys.executable, "-m", "cko", "fabricate", str(d), "--solid", mode,
                                "--scale-mm", f"{scale_mm:g}"], capture_output=True, text=True)
            made[mode, scale_mm] = d, r
        return made[mode, scale_mm]

    return make


def slice_model(prusa_slicer, model, gcode):
    """Run PrusaSlicer on ``model`` with :data:`PRINTER`, no display, an empty settings directory; returns
    (exit code, its output lines)."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    datadir = gcode.parent / f"{gcode.stem}-datadir"
    datadir.mkdir()
    r = subprocess.run([prusa_slicer, "--datadir", str(datadir), "--export-gcode", *PRINTER, "--output", str(gcode),
                        str(model)], capture_output=True, text=True, env=env, timeout=SLICE_SECONDS)
    return r.returncode, [line.strip() for line in (r.stdout + r.stderr).splitlines() if line.strip()]


def read_gcode(path):
    """The object's extrusion per layer and the recorded settings of PrusaSlicer G-code ``path``.

    Returns ``(layers, settings)``: ``layers`` maps each layer's ``;Z:`` (mm) to ``[filament, beads]``, the
    filament (mm of ``E``, absolute with ``G92`` resets) of its extruding moves, skirt and custom G-code left
    out, and those moves as ``(x0, y0, x1, y1, width)`` mm (width: the last ``;WIDTH:``); ``settings`` the
    ``; key = value`` lines.
    """
    layers, settings, z, kind, x, y, e, width = {}, {}, None, None, 0.0, 0.0, 0.0, None
    for line in Path(path).read_text().splitlines():
        if line.startswith(";Z:"):
            z = float(line[3:])
            layers.setdefault(z, [0.0, []])
        elif line.startswith(";TYPE:"):
            kind = line[6:].strip()
        elif line.startswith(";WIDTH:"):
            width = float(line[7:])
        elif line.startswith("; ") and " = " in line:
            key, _, value = line[2:].partition(" = ")
            settings[key.strip()] = value.strip()
        elif line.startswith("G92"):
            m = re.search(r"\bE(-?[\d.]+)", line)
            e = float(m.group(1)) if m else e
        elif line.startswith(("G0 ", "G1 ")):
            words = {w[0]: float(w[1:]) for w in line.split(";")[0].split()[1:] if w[0] in "XYZEF"}
            nx, ny, ne = words.get("X", x), words.get("Y", y), words.get("E", e)
            if ne > e and ("X" in words or "Y" in words) and z is not None and kind not in ("Skirt/Brim", "Custom"):
                layers[z][0] += ne - e
                layers[z][1].append((x, y, nx, ny, width))
            x, y, e = nx, ny, ne
    return layers, settings


def model_pieces(manifold, z, shift):
    """The connected pieces of ``manifold``'s cross-section at height ``z`` (mm), as shapely polygons moved by
    ``shift (2,)`` mm."""
    pieces = []
    for part in manifold.slice(z).decompose():
        rings = [np.asarray(r) + shift for r in part.to_polygons()]
        outer = int(np.argmax([Polygon(r).area for r in rings]))
        pieces.append(Polygon(rings[outer], [r for i, r in enumerate(rings) if i != outer]))
    return pieces


def misprinted_pieces(pieces, beads):
    """The model's ``pieces`` (polygons, mm) that a layer's ``beads`` ``(x0, y0, x1, y1, width)`` print broken
    (their moves in two or more connected pieces of beads) or leave out (no move, though a disc as wide as the
    nozzle fits in them): a list of (piece index, bead pieces printing it)."""
    b = np.asarray(beads, float)
    blobs = unary_union([LineString([(x0, y0), (x1, y1)]).buffer(w / 2) for x0, y0, x1, y1, w in b])
    blobs = list(getattr(blobs, "geoms", [blobs]))
    mx, my = (b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2            # each move's middle: inside its own bead
    blob = np.full(len(b), -1)
    for j, g in enumerate(blobs):
        blob[shapely.contains_xy(g, mx, my)] = j
    bad = []
    for i, p in enumerate(pieces):
        printing = set(blob[shapely.contains_xy(p, mx, my)].tolist())
        if len(printing) > 1 or (not printing and not p.buffer(-NOZZLE_MM / 2).is_empty):
            bad.append((i, len(printing)))
    return bad


def assert_sliced_cleanly(code, lines, model, gcode):
    """PrusaSlicer's run on ``model`` succeeded and said nothing but progress, and its G-code prints the whole
    model, inside the printer, on a first layer of at least ``FIRST_LAYER_MIN_AREA_MM2``, every layer's
    cross-section whole."""
    said = [line for line in lines if not PROGRESS.match(line)]
    assert code == 0 and not said, f"prusa-slicer exit {code} on {model.name}:\n" + "\n".join(said or lines[-20:])
    assert f"Slicing result exported to {gcode}" in lines
    layers, settings = read_gcode(gcode)
    assert {k: settings.get(k) for k in RECORDED} == RECORDED
    # every layer from the first holds an object extrusion, none missing, up to within a layer of the top
    z = sorted(layers)
    assert [round(v / LAYER_MM) for v in z] == list(range(1, len(z) + 1)), z
    assert all(layers[v][0] > 0 for v in z)
    mesh = trimesh.load(model, force="mesh")
    assert (len(z) + 1) * LAYER_MM >= mesh.extents[2], (len(z), mesh.extents[2])
    xy = np.concatenate([np.asarray(layers[v][1])[:, :4].reshape(-1, 2) for v in z])
    assert z[-1] <= HEIGHT_MM and np.all(xy >= 0) and np.all(xy <= BED_MM), (z[-1], xy.min(axis=0), xy.max(axis=0))
    # the first layer: the filament laid, as an area of the bed at the first layer's height
    filament = float(settings["filament_diameter"])
    contact = layers[z[0]][0] * math.pi * filament ** 2 / 4 / FIRST_LAYER_MM
    assert contact >= FIRST_LAYER_MIN_AREA_MM2, f"{model.name}: first layer lays {contact:.3g} mm^2 on the bed"
    # each layer: the model's cross-section at its middle (the model on the bed, centred as asked), printed whole
    manifold = m3.Manifold(m3.Mesh(vert_properties=np.asarray(mesh.vertices, np.float32),
                                   tri_verts=np.asarray(mesh.faces, np.uint32)))
    shift = np.asarray(CENTRE_MM) - mesh.bounds[:, :2].mean(axis=0)
    bad = {}
    for v in z:
        wrong = misprinted_pieces(model_pieces(manifold, mesh.bounds[0, 2] + v - LAYER_MM / 2, shift), layers[v][1])
        if wrong:
            bad[v] = wrong
    assert not bad, (f"{model.name}: {len(bad)} of {len(z)} layers print a piece of the model broken up or not at "
                     f"all (layer z: [(piece, connected bead pieces printing it)]): {dict(list(bad.items())[:5])}")


@pytest.mark.parametrize("ext", ["stl", "3mf"])
@pytest.mark.parametrize("mode", list(SOLIDS))
def test_prusaslicer_slices_the_solid_cleanly(prusa_slicer, fabricated, mode, ext):
    d, r = fabricated(mode, SOLIDS[mode])
    assert r.returncode == 0, r.stderr[-3000:]
    model = d / f"model.{ext}"
    gcode = d / f"model-{ext}.gcode"
    assert_sliced_cleanly(*slice_model(prusa_slicer, model, gcode), model, gcode)


@pytest.mark.parametrize("scale_mm", [2, 5, 10])
def test_a_truss_cko_makes_at_any_scale_is_one_prusaslicer_prints(prusa_slicer, fabricated, scale_mm):
    """At small scales a truss's bars and joints are thinner than a nozzle: cko either refuses (exit 2 or 3,
    one error line, no solid written) or makes a truss that PrusaSlicer slices cleanly."""
    d, r = fabricated("truss", scale_mm)
    if r.returncode != 0:
        errors = [line for line in r.stderr.splitlines() if "error" in line.lower()]
        assert r.returncode in (2, 3) and len(errors) == 1 and "Traceback" not in r.stderr, r.stderr[-3000:]
        assert not (d / "model.stl").exists() and not (d / "model.3mf").exists()
        return
    gcode = d / "model-stl.gcode"
    assert_sliced_cleanly(*slice_model(prusa_slicer, d / "model.stl", gcode), d / "model.stl", gcode)
