"""cko.fabrication.exchange.dxf on its own: perforation arithmetic, the file as ezdxf reads it, and
verify_dxf catching each kind of damage a file can have."""

import math
import re

import ezdxf
import ezdxf.bbox
import numpy as np
import pytest

import cko
from cko.errors import FabricationError, VerificationError
from cko.fabrication.exchange import dxf as dxf_module
from cko.fabrication.exchange.dxf import COLOUR_PROFILES, DxfOptions, perforation, verify_dxf, write_dxf

SPEC = {"name": "one", "kind": "energy", "n": 8, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}
SCALE = 40.0


@pytest.fixture(scope="module")
def pattern():
    t = cko.solve(SPEC).tessellation
    return cko.crease_pattern(t, scale_mm=SCALE)


def _expected(pattern):
    """What sheet 0 must hold, from the pattern's pieces: crease segments (mm), their layers, lengths."""
    segs, layers, lengths = [], [], []
    layer_of = {"M": "MOUNTAIN", "V": "VALLEY", "F": "NOTES"}
    for p in (p for p in pattern.pieces if p.sheet == 0):
        segs.append(p.vertices[p.edges[p.crease]])
        layers += [layer_of[a] for a in p.crease_assignment]
        lengths.append(p.design_length[p.crease])
    return np.concatenate(segs), np.array(layers), np.concatenate(lengths)


# ------------------------------------------------------------------------------------------ perforation
@pytest.mark.parametrize("length, cut, bridge, margin", [(50.0, 2.0, 1.0, 1.5), (10.0, 1.0, 1.0, 1.0),
                                                         (3.3, 0.5, 0.25, 1.0), (7.0, 20.0, 1.0, 0.5)])
def test_perforation_keeps_exact_bridges_and_margins(length, cut, bridge, margin):
    angle = 0.7
    p = np.array([3.0, -2.0])
    q = p + length * np.array([math.cos(angle), math.sin(angle)])
    segs = perforation(p, q, cut_mm=cut, bridge_mm=bridge, margin_mm=margin)
    u = (q - p) / length
    s = (segs - p) @ u                                             # positions along the crease, mm
    off = np.abs((segs - p) @ np.array([-u[1], u[0]]))             # distance from the crease's line
    assert np.max(off) < 1e-12
    assert s[0, 0] == pytest.approx(margin, abs=1e-12) and s[-1, 1] == pytest.approx(length - margin, abs=1e-12)
    k = len(segs)
    assert k == max(1, round((length - 2 * margin + bridge) / (cut + bridge)))
    np.testing.assert_allclose(s[1:, 0] - s[:-1, 1], bridge, atol=1e-12)          # bridges exactly bridge_mm
    cuts = s[:, 1] - s[:, 0]
    np.testing.assert_allclose(cuts, cuts[0], atol=1e-12)                      # equal cuts
    assert cuts.sum() + (k - 1) * bridge == pytest.approx(length - 2 * margin, abs=1e-12)


def test_perforation_refuses_a_crease_shorter_than_its_margins():
    with pytest.raises(FabricationError, match="too short to perforate"):
        perforation([0, 0], [1.9, 0], cut_mm=1.0, bridge_mm=1.0, margin_mm=1.0)


# --------------------------------------------------------------------------------- the file as read back
@pytest.mark.parametrize("profile", sorted(COLOUR_PROFILES))
def test_the_file_holds_every_crease_on_its_layer_in_mm(pattern, tmp_path, profile):
    path = tmp_path / "cp.dxf"
    written = write_dxf(pattern, path, options=DxfOptions(colours=profile))
    assert written.paths == [str(path)] and all(c.passed for c in written.checks)
    doc = ezdxf.readfile(path)                                  # an independent re-read, not verify_dxf
    assert doc.header["$INSUNITS"] == 4 and doc.header["$MEASUREMENT"] == 1
    colours = COLOUR_PROFILES[profile]
    assert {name: doc.layers.get(name).color for name in colours} == colours
    segs, layers, lengths = _expected(pattern)
    msp = doc.modelspace()
    for layer in ("MOUNTAIN", "VALLEY"):
        lines = list(msp.query(f'LINE[layer=="{layer}"]'))
        assert len(lines) == int(np.sum(layers == layer)) > 0
        got = np.sort([math.dist(tuple(e.dxf.start)[:2], tuple(e.dxf.end)[:2]) for e in lines])
        np.testing.assert_allclose(got, np.sort(lengths[layers == layer]), atol=1e-6)
        assert {e.dxf.color for e in lines} == {colours[layer]}
    outlines = list(msp.query("LWPOLYLINE"))
    assert len(outlines) == sum(p.sheet == 0 for p in pattern.pieces)
    assert all(e.closed and e.dxf.layer == "CUT" for e in outlines)
    areas = sorted(abs(_shoelace(np.asarray(e.get_points("xy")))) for e in outlines)
    np.testing.assert_allclose(areas, sorted(p.outline().area for p in pattern.pieces if p.sheet == 0), rtol=1e-9)


def _shoelace(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1))


def test_a_kerf_offsets_every_outline_outward_by_half_of_it(pattern, tmp_path):
    kerf = 0.2
    write_dxf(pattern, tmp_path / "k.dxf", options=DxfOptions(kerf_mm=kerf))
    msp = ezdxf.readfile(tmp_path / "k.dxf").modelspace()
    got = sorted(abs(_shoelace(np.asarray(e.get_points("xy")))) for e in msp.query("LWPOLYLINE"))
    outlines = sorted((p.outline() for p in pattern.pieces if p.sheet == 0), key=lambda o: o.area)
    # a mitred outward offset by r adds perimeter * r plus the corners' small mitre triangles
    for area, o in zip(got, outlines):
        r = kerf / 2
        assert o.area + o.length * r <= area <= o.area + o.length * r + 50 * r * r


# ------------------------------------------------------------------------------- verify_dxf catches damage
def _verify(pattern, path, options=DxfOptions()):
    from cko.fabrication.exchange.dxf import sheet_content

    outlines, creases, layers, lengths, _ = sheet_content(pattern, 0, options)
    return {c.name: c for c in verify_dxf(path, outlines=outlines, creases=creases, layers=layers,
                                          lengths=lengths, sheet_mm=pattern.sheet_mm, options=options)}


def _damaged(pattern, tmp_path, damage):
    path = tmp_path / "cp.dxf"
    write_dxf(pattern, path)
    doc = ezdxf.readfile(path)
    damage(doc.modelspace())
    doc.saveas(path)
    return {name: c for name, c in _verify(pattern, path).items() if not c.passed}


def _first_crease(msp):
    return next(iter(msp.query('LINE[layer=="MOUNTAIN"]')))


def test_verify_passes_an_undamaged_file(pattern, tmp_path):
    write_dxf(pattern, tmp_path / "cp.dxf")
    assert all(c.passed for c in _verify(pattern, tmp_path / "cp.dxf").values())


def test_verify_finds_a_crease_of_the_wrong_length(pattern, tmp_path):
    def stretch(msp):
        e = _first_crease(msp)
        s, t = np.array(tuple(e.dxf.start)), np.array(tuple(e.dxf.end))
        e.dxf.end = tuple(t - 0.01 * (t - s) / np.linalg.norm(t - s))       # 10 um shorter
    bad = _damaged(pattern, tmp_path, stretch)
    assert list(bad) == ["DXF creases on their layer with the design length (max error, mm)"]
    assert bad["DXF creases on their layer with the design length (max error, mm)"].value == pytest.approx(0.01, rel=1e-6)


def test_verify_finds_a_crease_on_the_wrong_layer(pattern, tmp_path):
    def relayer(msp):
        e = _first_crease(msp)
        e.dxf.layer, e.dxf.color = "VALLEY", COLOUR_PROFILES["standard"]["VALLEY"]
    assert "DXF creases on their layer with the design length (max error, mm)" in _damaged(pattern, tmp_path, relayer)


def test_verify_finds_a_segment_drawn_twice(pattern, tmp_path):
    def double(msp):
        e = _first_crease(msp)
        msp.add_line(e.dxf.start, e.dxf.end, dxfattribs={"layer": "MOUNTAIN", "color": e.dxf.color})
    assert "DXF segments drawn once (overlapping pairs)" in _damaged(pattern, tmp_path, double)


def test_verify_finds_geometry_off_the_sheet_and_a_wrong_unit(pattern, tmp_path):
    W, H = pattern.sheet_mm

    def off_sheet(msp):
        msp.add_line((W - 1.0, 5.0), (W + 3.0, 5.0), dxfattribs={"layer": "NOTES", "color": 8})
    bad = _damaged(pattern, tmp_path, off_sheet)
    assert bad["DXF geometry on the sheet (max overhang, mm)"].value == pytest.approx(3.0, abs=1e-9)

    path = tmp_path / "inch.dxf"
    write_dxf(pattern, path)
    doc = ezdxf.readfile(path)
    doc.header["$INSUNITS"] = 1
    doc.saveas(path)
    assert not _verify(pattern, path)["DXF units are mm ($INSUNITS = 4; value is $INSUNITS)"].passed


def test_an_unreadable_file_is_one_failed_check(pattern, tmp_path):
    path = tmp_path / "junk.dxf"
    path.write_text("not a dxf")
    (check,) = _verify(pattern, path).values()
    assert not check.passed and check.name.startswith("DXF re-read")


def test_a_file_failing_verification_never_appears(pattern, tmp_path, monkeypatch):
    import cko.fabrication.exchange.dxf as dxf
    from cko.check import Check

    real = dxf.verify_dxf
    monkeypatch.setattr(dxf, "verify_dxf", lambda *a, **k: real(*a, **k) + [Check("forced", False, 1, 0)])
    with pytest.raises(VerificationError, match="DXF verification failed: forced"):
        write_dxf(pattern, tmp_path / "cp.dxf")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kwargs, needle", [({"crease": "dotted"}, "'crease' must be 'line' or 'perforated'"),
                                            ({"colours": "pink"}, "'colours' must be one of"),
                                            ({"colours": {"CUT": 300}}, "ACI colour 1..255"),
                                            ({"crease": "perforated", "kerf_mm": 2.0}, "not wider than the kerf")])
def test_bad_options_are_refused_in_one_line(kwargs, needle):
    with pytest.raises(FabricationError, match=needle) as e:
        DxfOptions(**kwargs)
    assert "\n" not in str(e.value)


# ------------------------------------------------------------ bulk writing and reading, against ezdxf itself
def _reference_cuts(p, q, cut, bridge, margin):
    """The cuts of one perforated crease, one cut at a time (the arithmetic of the per-crease writer)."""
    L = float(np.linalg.norm(q - p))
    span = L - 2.0 * margin
    k = max(1, int(round((span + bridge) / (cut + bridge))))
    if k > 1 and span - (k - 1) * bridge <= 0.0:
        k = 1
    length = (span - (k - 1) * bridge) / k
    u = (q - p) / L
    out = []
    for i in range(k):
        start = margin + i * (length + bridge)
        out.append([p + start * u, p + (start + length) * u])
    return np.array(out)


@pytest.mark.parametrize("cut, bridge, margin", [(1.0, 1.0, 1.0), (2.0, 0.5, 1.5), (0.3, 0.1, 0.2), (20.0, 1.0, 0.5)])
def test_perforations_are_the_cuts_of_one_crease_at_a_time_to_the_bit(cut, bridge, margin):
    rng = np.random.default_rng(7)
    p = rng.uniform(-500.0, 4000.0, (300, 2))
    q = p + rng.uniform(2.0 * margin + 0.1, 300.0, (300, 1)) * np.stack([np.cos(a := rng.uniform(0, 2 * np.pi, 300)),
                                                                          np.sin(a)], axis=1)
    segs, crease = dxf_module.perforations(p, q, cut_mm=cut, bridge_mm=bridge, margin_mm=margin)
    ref = [_reference_cuts(a, b, cut, bridge, margin) for a, b in zip(p, q)]
    assert np.array_equal(crease, np.repeat(np.arange(300), [len(r) for r in ref]))
    assert np.array_equal(segs, np.concatenate(ref))                      # bit for bit, not approximately


def test_perforations_refuse_the_first_crease_too_short():
    p = np.zeros((3, 2))
    q = np.array([[5.0, 0.0], [1.5, 0.0], [0.0, 1.8]])
    with pytest.raises(FabricationError, match="a crease of 1.500 mm is too short to perforate"):
        dxf_module.perforations(p, q, cut_mm=1.0, bridge_mm=1.0, margin_mm=1.0)


def _ezdxf_reference(pattern, sheet, options, title, path):
    """The sheet written entity by entity with ezdxf's own API (add_lwpolyline, add_line, add_text), saved by ezdxf."""
    colours = options.colour_map()
    doc = ezdxf.new("R2010", setup=True, units=ezdxf.units.MM)
    doc.header["$MEASUREMENT"] = 1
    for name, aci in colours.items():
        doc.layers.add(name, color=aci, linetype="CONTINUOUS", lineweight=0)
    msp = doc.modelspace()
    att = {name: {"layer": name, "color": aci, "linetype": "CONTINUOUS", "lineweight": 0} for name, aci in colours.items()}
    pieces = [p for p in pattern.pieces if p.sheet == sheet]
    for p in pieces:
        msp.add_lwpolyline(np.asarray(p.outline().exterior.coords)[:-1], format="xy", close=True, dxfattribs=att["CUT"])
    layer_of = {"M": "MOUNTAIN", "V": "VALLEY", "F": "NOTES"}
    for p in pieces:
        for (a, b), m in zip(p.vertices[p.edges[p.crease]], p.crease_assignment):
            layer = layer_of[m]
            cuts = [(a, b)] if options.crease == "line" or layer == "NOTES" else _reference_cuts(
                a, b, options.cut_mm, options.bridge_mm, options.vertex_margin_mm)
            for s, e in cuts:
                msp.add_line(s, e, dxfattribs=att[layer])
    for lb in (lb for p in pieces for lb in p.labels):
        msp.add_text(lb.text, height=lb.height, rotation=lb.angle, dxfattribs=att["NOTES"]).set_placement(
            tuple(lb.xy), align=ezdxf.enums.TextEntityAlignment.MIDDLE_CENTER)
    msp.add_text(title, height=3.0, dxfattribs=att["NOTES"]).set_placement(
        (2.0, pattern.sheet_mm[1] - 2.0), align=ezdxf.enums.TextEntityAlignment.TOP_LEFT)
    # the header: extents of the lines and outlines by ezdxf's own bounding boxes, limits the sheet
    box = ezdxf.bbox.extents(msp.query("LINE LWPOLYLINE"))
    msp.reset_extents((box.extmin.x, box.extmin.y, 0.0), (box.extmax.x, box.extmax.y, 0.0))
    msp.reset_limits((0.0, 0.0), tuple(map(float, pattern.sheet_mm)))
    doc.saveas(path)


#: Header variables and metadata ezdxf stamps with the time or a fresh GUID on every save.
_STAMPED = {b"$TDCREATE", b"$TDUCREATE", b"$TDUPDATE", b"$TDUUPDATE", b"$FINGERPRINTGUID", b"$VERSIONGUID"}


def _unstamped(data):
    """The file's lines with the values of :data:`_STAMPED` and ezdxf's ``<version> @ <time>`` stamps blanked."""
    lines = data.split(b"\n")
    stamp = re.compile(rb"^\d+\.\d+\.\d+ @ \d{4}-\d\d-\d\dT[0-9:.+]+$")
    return [b"*" if (i >= 2 and lines[i - 2] in _STAMPED) or stamp.match(x) else x for i, x in enumerate(lines)]


def _line_coordinates_rounded(lines):
    """The file's lines (as :func:`_unstamped` gives them) with every LINE entity's coordinates (group codes
    10, 20, 11, 21) written with 10 decimals, as cko's writer writes them; and how many were rewritten."""
    out, entity, count = list(lines), None, 0
    for i in range(0, len(out) - 1, 2):
        code = out[i].strip()
        if code == b"0":
            entity = out[i + 1]
        elif entity == b"LINE" and code in (b"10", b"20", b"11", b"21"):
            out[i + 1] = b"%.10f" % float(out[i + 1])
            count += 1
    return out, count


@pytest.mark.parametrize("crease", ["line", "perforated"])
def test_the_file_is_byte_for_byte_what_ezdxf_writes_entity_by_entity(strips, tmp_path, crease):
    options = DxfOptions(crease=crease)
    for sheet in range(strips.sheets):
        title = f"sheet {sheet + 1}: \u00e9t\u00e9"
        _ezdxf_reference(strips, sheet, options, title, tmp_path / "ref.dxf")
        write_dxf(strips, tmp_path / "cp.dxf", sheet=sheet, options=options, title=title)
        got, want = (tmp_path / "cp.dxf").read_bytes(), (tmp_path / "ref.dxf").read_bytes()
        # every byte ezdxf writes, but the crease lines' coordinates: 10 decimals, not ezdxf's shortest repr
        (mine, n_mine), (theirs, n_theirs) = (_line_coordinates_rounded(_unstamped(x)) for x in (got, want))
        lines = got.count(b"\n  0\nLINE\n")
        assert mine == theirs and n_mine == n_theirs == 4 * lines == 4 * want.count(b"\n  0\nLINE\n") > 0
        assert sum(x != y for x, y in zip(got.split(b"\n"), want.split(b"\n"))) <= 8 + n_mine     # the stamps, the coordinates


def test_the_bulk_parse_reads_what_ezdxf_reads(strips, tmp_path):
    from cko.fabrication.exchange.dxf import _read_dxf

    path = tmp_path / "cp.dxf"
    write_dxf(strips, path, options=DxfOptions(crease="perforated"), title="t")
    doc, bulk = _read_dxf(path)
    full = ezdxf.readfile(path).modelspace()
    want = {e.dxf.handle: (e.dxf.owner, e.dxf.layer, e.dxf.color, tuple(e.dxf.start)[:2] + tuple(e.dxf.end)[:2])
            for e in full.query("LINE")}
    got = {e.dxf.handle: (e.dxf.owner, e.dxf.layer, e.dxf.color, tuple(e.dxf.start)[:2] + tuple(e.dxf.end)[:2])
           for e in doc.modelspace().query("LINE")}
    n = len(bulk.segments)
    assert n > 500 and len(got) == 1
    got.update({h: (o, layer, int(c), tuple(s.ravel())) for h, o, layer, c, s in
                zip(bulk.handles[:n], bulk.owners[:n], bulk.layers[:n], bulk.colours[:n], bulk.segments)})
    assert got == want                                              # every coordinate equal, not close
    texts = {e.dxf.handle: (e.dxf.owner, e.dxf.layer, e.dxf.color) for e in full.query("TEXT")}
    parsed = {e.dxf.handle: (e.dxf.owner, e.dxf.layer, e.dxf.color) for e in doc.modelspace().query("TEXT")}
    parsed.update({h: (o, layer, int(c)) for h, o, layer, c in
                   zip(bulk.handles[n:], bulk.owners[n:], bulk.layers[n:], bulk.colours[n:])})
    assert parsed == texts and len(bulk.handles) - n == len(texts) - 2          # the first and the title: ezdxf's


# ----------------------------------------------------------------------- damage to a perforated file
PERFORATED = DxfOptions(crease="perforated")
LENGTH = "DXF creases on their layer with the design length (max error, mm)"


def _damaged_text(pattern, tmp_path, damage, options=PERFORATED):
    """Write sheet 0, apply ``damage`` to the file's text, verify."""
    path = tmp_path / "cp.dxf"
    write_dxf(pattern, path, options=options)
    path.write_text(damage(path.read_text()))
    return {name: c for name, c in _verify(pattern, path, options).items() if not c.passed}


def _damaged_doc(pattern, tmp_path, damage, options=PERFORATED):
    """Write sheet 0, re-save it through ezdxf after ``damage`` to its model space, verify."""
    path = tmp_path / "cp.dxf"
    write_dxf(pattern, path, options=options)
    doc = ezdxf.readfile(path)
    damage(doc.modelspace())
    doc.saveas(path)
    return {name: c for name, c in _verify(pattern, path, options).items() if not c.passed}


def _cut_lines(msp, layer="MOUNTAIN"):
    return list(msp.query(f'LINE[layer=="{layer}"]'))


def test_verify_passes_an_undamaged_perforated_file_also_after_ezdxf_resaves_it(strips, tmp_path):
    assert _damaged_doc(strips, tmp_path, lambda msp: None) == {}


def test_verify_finds_a_perforation_cut_10_um_short(strips, tmp_path):
    def shorten(msp):
        e = _cut_lines(msp)[37]                                     # a cut in the middle of a crease
        s, t = np.array(tuple(e.dxf.start)), np.array(tuple(e.dxf.end))
        e.dxf.end = tuple(t - 0.01 * (t - s) / np.linalg.norm(t - s))
    bad = _damaged_doc(strips, tmp_path, shorten)
    assert list(bad) == [LENGTH] and bad[LENGTH].value == pytest.approx(0.01, rel=1e-6)     # a bridge 10 um long


def test_verify_finds_a_perforation_cut_on_the_wrong_layer_missing_or_drawn_twice(strips, tmp_path):
    def relayer(msp):
        e = _cut_lines(msp)[5]
        e.dxf.layer, e.dxf.color = "VALLEY", COLOUR_PROFILES["standard"]["VALLEY"]
    assert LENGTH in _damaged_doc(strips, tmp_path, relayer)
    assert LENGTH in _damaged_doc(strips, tmp_path, lambda msp: msp.delete_entity(_cut_lines(msp)[9]))

    def double(msp):
        e = _cut_lines(msp)[3]
        msp.add_line(e.dxf.start, e.dxf.end, dxfattribs={"layer": "MOUNTAIN", "color": e.dxf.color,
                                                         "linetype": "CONTINUOUS", "lineweight": 0})
    assert "DXF segments drawn once (overlapping pairs)" in _damaged_doc(strips, tmp_path, double)


def test_verify_finds_a_cut_off_the_sheet_outside_its_outline(strips, tmp_path):
    W, _ = strips.sheet_mm

    def off_sheet(msp):
        msp.add_line((W - 1.0, 5.0), (W + 3.0, 5.0), dxfattribs={"layer": "NOTES", "color": 8,
                                                                 "linetype": "CONTINUOUS", "lineweight": 0})
    bad = _damaged_doc(strips, tmp_path, off_sheet)
    assert bad["DXF geometry on the sheet (max overhang, mm)"].value == pytest.approx(3.0, abs=1e-9)
    assert bad["DXF creases inside their outline (outside)"].value == 1


def _nth_line(text, k):
    """Start and end of the ``k``-th LINE entity's text (the next entity's start)."""
    start = -1
    for _ in range(k + 1):
        start = text.index("\n  0\nLINE\n", start + 1)
    return start + 1, text.index("\n  0\n", start + 1) + 1


def test_verify_finds_an_entity_copied_in_the_text_and_a_number_that_is_not_one(strips, tmp_path):
    def copy(text):
        a, b = _nth_line(text, 20)
        return text[:b] + text[a:b] + text[b:]                     # the same LINE, handle and all, twice
    bad = _damaged_text(strips, tmp_path, copy)
    assert bad["DXF re-read without audit errors (errors)"].value == 1
    assert "DXF segments drawn once (overlapping pairs)" in bad

    def garble(text):
        a, b = _nth_line(text, 30)
        return text[:a] + text[a:b].replace("\n 21\n", "\n 21\n1.2.3e", 1) + text[b:]
    (check,) = _damaged_text(strips, tmp_path, garble).values()
    assert check.name.startswith("DXF re-read (DXFStructureError")


def test_verify_finds_a_label_on_a_layer_of_its_own(strips, tmp_path):
    def relabel(text):
        start = text.index("\n  0\nTEXT\n", text.index("\n  0\nTEXT\n") + 1) + 1       # the second label
        return text[:start] + text[start:].replace("  8\nNOTES\n", "  8\nLABELS\n", 1)
    bad = _damaged_text(strips, tmp_path, relabel)
    assert bad["DXF entities LINE/LWPOLYLINE/TEXT on known layers with their layer's colour (others)"].value == 1


@pytest.mark.parametrize("sheet_mm", [(210.0, 297.0), (600.0, 400.0)])
def test_the_header_gives_the_drawing_extents_and_the_sheet_limits(tmp_path, sheet_mm):
    t = cko.solve(SPEC).tessellation
    cp = cko.crease_pattern(t, scale_mm=SCALE, sheet_mm=sheet_mm)
    write_dxf(cp, tmp_path / "cp.dxf")
    doc = ezdxf.readfile(tmp_path / "cp.dxf")
    points = np.concatenate([np.asarray(e.get_points("xy")) for e in doc.modelspace().query("LWPOLYLINE")]
                            + [np.array([[e.dxf.start.x, e.dxf.start.y], [e.dxf.end.x, e.dxf.end.y]])
                               for e in doc.modelspace().query("LINE")])
    np.testing.assert_allclose(doc.header["$LIMMIN"][:2], (0.0, 0.0))
    np.testing.assert_allclose(doc.header["$LIMMAX"][:2], sheet_mm)                    # not always 420 x 297
    np.testing.assert_allclose(doc.header["$EXTMIN"][:2], points.min(axis=0), atol=1e-9)  # not +1e20
    np.testing.assert_allclose(doc.header["$EXTMAX"][:2], points.max(axis=0), atol=1e-9)  # not -1e20
    assert 0 <= doc.header["$EXTMIN"][0] < doc.header["$EXTMAX"][0] <= sheet_mm[0]
