"""The print-and-fold PDF, read back by independent readers: pypdf (page count, page sizes in points, the
calibration squares from the content operators, the page labels, /PrintScaling /None, every crease's length
in points at 72/25.4 per mm) and pdfium (a real renderer: the 10 mm square is 118.1 px at 300 dpi); tiled
patterns (tiles cover the drawing, seams with matching registration marks), one page for a small pattern;
damage is caught and never left behind; an unknown paper is refused."""

import copy
import math
import os
import re

import numpy as np
import pypdfium2 as pdfium
import pytest
import shapely
from pypdf import PdfReader
from pypdf.generic import ContentStream

import cko
from cko import tolerances as tol
from cko.bench.problems import FIG8A, surface_spec
from cko.errors import FabricationError, VerificationError
from cko.fabrication.exchange import pdf
from cko.fabrication.exchange.dxf import DxfOptions, sheet_content
from cko.fabrication.exchange.formats import FabricationJob
from cko.fabrication.labels import label_boxes

PT = 72.0 / 25.4                                          # points per mm, from the definitions of both
PAPERS_PT = {"A4": (210.0 * PT, 297.0 * PT), "letter": (8.5 * 72.0, 11.0 * 72.0)}


@pytest.fixture(scope="module")
def tiled():
    """Figure 8(a), 3 x 8, at 12 mm per unit on one 600 x 450 mm sheet: 8 A4 pages, seams both ways."""
    t = cko.solve(surface_spec("f8a", FIG8A, 3, 8)).tessellation
    return cko.crease_pattern(t, scale_mm=12.0, sheet_mm=(600.0, 450.0))


@pytest.fixture(scope="module")
def small():
    t = cko.solve({"name": "one", "kind": "energy", "n": 6,
                   "targets": [{"h1": 0.7, "h2": 0.2, "barrier": 5e-4}]}).tessellation
    return cko.crease_pattern(t, scale_mm=20.0, sheet_mm=(420.0, 297.0))


def _ops(reader, page):
    """pypdf's operators of a page with the CTM (pt per user unit) and whether a clip is set, in order."""
    ctm, clip, stack, out = np.eye(3), False, [], []
    for operands, op in ContentStream(page.get_contents(), reader).operations:
        if op == b"q":
            stack.append((ctm, clip))
        elif op == b"Q":
            ctm, clip = stack.pop()
        elif op == b"cm":
            a, b, c, d, e, f = (float(x) for x in operands)
            ctm = np.array([[a, b, 0.0], [c, d, 0.0], [e, f, 1.0]]) @ ctm
        elif op == b"W":
            clip = True
        out.append((op, operands, ctm, clip))
    return out


def _pypdf_drawing(reader, page):
    """What pypdf reads of a page: stroked rectangles outside the clip (w, h in pt, x, y in pt), and the
    two-point subpaths inside it by dash array: ``{dash: [(user-space key, length in pt)]}``, the clip and
    the drawing's CTM."""
    rects, lines, pending, current, dash, clip_rect = [], {}, [], None, (), None
    drawing_ctm = None
    for op, operands, ctm, clip in _ops(reader, page):
        if op == b"re":
            x, y, w, h = (float(v) for v in operands)
            pending.append(("re", (x, y, w, h), ctm))
        elif op == b"m":
            current = [tuple(float(v) for v in operands)]
            pending.append(("path", current, ctm))
        elif op == b"l":
            current.append(tuple(float(v) for v in operands))
        elif op == b"c":
            current += [(math.nan, math.nan)] * 3           # a curve: not a line
        elif op == b"d":
            dash = tuple(float(v) for v in operands[0])
        elif op == b"n" and clip and clip_rect is None:
            x, y, w, h = pending[-1][1]
            p = np.array([[x, y, 1.0], [x + w, y + h, 1.0]]) @ ctm
            clip_rect = (p[0, 0], p[0, 1], p[1, 0], p[1, 1])
            pending = []
        elif op == b"S":
            for kind, data, m in pending:
                if kind == "re" and not clip:
                    rects.append((data[2] * m[0, 0], data[3] * m[1, 1], data[0] * m[0, 0] + m[2, 0],
                                  data[1] * m[1, 1] + m[2, 1]))
                elif kind == "path" and clip and len(data) == 2:
                    drawing_ctm = m
                    (x0, y0), (x1, y1) = data
                    a = np.array([[x0, y0, 1.0], [x1, y1, 1.0]]) @ m
                    lines.setdefault(dash, []).append(((x0, y0, x1, y1), float(np.linalg.norm(a[1] - a[0]))))
            pending = []
    return rects, lines, clip_rect, drawing_ctm


@pytest.mark.parametrize("paper", ["A4", "letter"])
def test_pypdf_reads_the_pages_their_size_the_squares_and_the_labels(tiled, tmp_path, paper):
    path = tmp_path / "cp.pdf"
    w = pdf.write_print_pdf(tiled, path, paper=paper, title="cko strips (f8a): 12 mm per unit")
    assert all(c.passed for c in w.checks)
    reader = PdfReader(path)
    layout = pdf.print_layout(tiled, paper)
    assert len(reader.pages) == len(layout) > 1
    assert reader.trailer["/Root"]["/ViewerPreferences"]["/PrintScaling"] == "/None"
    assert reader.metadata.title == "cko strips (f8a): 12 mm per unit"
    want = PAPERS_PT[paper]
    for k, (page, tile) in enumerate(zip(reader.pages, layout)):
        size = (float(page.mediabox.width), float(page.mediabox.height))
        assert size in [pytest.approx(want, abs=1e-3), pytest.approx(want[::-1], abs=1e-3)]
        rects, _, clip, _ = _pypdf_drawing(reader, page)
        squares = sorted((w_, h_) for w_, h_, _, _ in rects)
        assert squares == [pytest.approx((10.0 * PT, 10.0 * PT), abs=1e-3), pytest.approx((72.0, 72.0), abs=1e-3)]
        x0, y0, x1, y1 = clip                         # the drawing keeps 10 mm margins and the 30 mm band clear
        assert x0 >= 10.0 * PT - 1e-9 and x1 <= size[0] - 10.0 * PT + 1e-9 and y1 <= size[1] - 10.0 * PT + 1e-9
        assert y0 >= 40.0 * PT - 1e-9
        text = page.extract_text()
        assert (f"cko strips (f8a): 12 mm per unit; sheet 1 of 1, page {tile.row}-{tile.column} ({k + 1} of "
                f"{len(layout)})") in text
        assert "Print at 100 % (actual size), no fit to page" in text
        for word in ("cut", "mountain fold", "valley fold"):
            assert word in text


def test_every_crease_has_its_design_length_in_points_and_a_style_for_black_and_white(tiled, tmp_path):
    """pypdf's lines, each drawn once on the sheet (a line in an overlap is on both pages: the same numbers),
    measured in points on the page: their lengths / (72/25.4) are the design's lengths times the scale."""
    path = tmp_path / "cp.pdf"
    pdf.write_print_pdf(tiled, path)
    reader = PdfReader(path)
    by_dash = {}
    for page in reader.pages:
        _, lines, _, ctm = _pypdf_drawing(reader, page)
        assert ctm[0, 0] == pytest.approx(PT, rel=1e-15) and ctm[1, 1] == pytest.approx(PT, rel=1e-15)
        for dash, items in lines.items():
            by_dash.setdefault(dash, {}).update(dict(items))
    _, _, layers, lengths, _ = sheet_content(tiled, 0, DxfOptions())
    dash_dot = [d for d in by_dash if len(d) == 4]
    dashed = [d for d in by_dash if len(d) == 2]
    assert len(dash_dot) == 1 and len(dashed) == 1        # mountain dash-dot, valley dashed
    for dash, layer in ((dash_dot[0], "MOUNTAIN"), (dashed[0], "VALLEY")):
        got = np.sort(np.array(list(by_dash[dash].values())) / PT)
        want = np.sort(lengths[np.asarray(layers) == layer])
        assert len(got) == len(want) > 0
        np.testing.assert_allclose(got, want, rtol=0, atol=tol.DXF_LENGTH_ATOL_MM)


def test_the_own_reader_finds_every_crease_of_every_sheet(strips, tmp_path):
    path = tmp_path / "cp.pdf"
    pdf.write_print_pdf(strips, path, paper="letter")
    doc = pdf.read_print_pdf(path)
    assert len(doc.pages) == strips.sheets == 2                # each sheet fits one page
    for s, page in enumerate(doc.pages):
        _, _, layers, lengths, labels = sheet_content(strips, s, DxfOptions())
        for style, layer in (("mountain", "MOUNTAIN"), ("valley", "VALLEY")):
            got = np.sort(np.linalg.norm(np.diff(page.segments[style], axis=1)[:, 0], axis=1))
            np.testing.assert_allclose(got, np.sort(lengths[np.asarray(layers) == layer]), rtol=0,
                                       atol=tol.DXF_LENGTH_ATOL_MM)
        assert sorted(t for t, _, _ in page.labels) == sorted(lb.text for lb in labels)
        assert len(page.outlines) == len({p.name for p in strips.pieces if p.sheet == s})


def test_pdfium_draws_the_10_mm_square_118_px_wide_at_300_dpi(small, tmp_path):
    path = tmp_path / "cp.pdf"
    pdf.write_print_pdf(small, path)
    reader = PdfReader(path)
    assert len(reader.pages) == 1                              # a small pattern: one page
    rects, _, _, _ = _pypdf_drawing(reader, reader.pages[0])
    H = float(reader.pages[0].mediabox.height)
    doc = pdfium.PdfDocument(str(path))
    dpi = 300.0
    img = np.asarray(doc[0].render(scale=dpi / 72.0, grayscale=True).to_pil().convert("L"), float)
    px = dpi / 72.0
    for w, h, x, y in rects:
        # a row and a column a quarter into the square (clear of its caption): the two dark edges' centres
        row = int(round((H - (y + 0.25 * h)) * px))
        col = int(round((x + 0.25 * w) * px))
        lo, hi = int((x - 3.0 * PT) * px), int((x + w + 3.0 * PT) * px)
        top, bottom = int((H - y - h - 3.0 * PT) * px), int((H - y + 3.0 * PT) * px)
        for profile, start, want in ((img[row, lo:hi], lo, w * px), (img[top:bottom, col], top, h * px)):
            dark = np.flatnonzero(profile < 128)
            runs = np.split(dark, np.flatnonzero(np.diff(dark) > 1) + 1)
            assert len(runs) == 2, len(runs)
            width = float(np.mean(runs[1]) - np.mean(runs[0]))
            assert width == pytest.approx(want, abs=2.0)
            assert want in (pytest.approx(10.0 / 25.4 * dpi, abs=1e-6), pytest.approx(dpi, abs=1e-6))
    text = doc[0].get_textpage().get_text_range()
    assert "sheet 1 of 1, page 1-1 (1 of 1)" in text


def test_a_pattern_bigger_than_a_page_is_tiled_with_overlaps_and_marks(tiled, tmp_path):
    path = tmp_path / "cp.pdf"
    pdf.write_print_pdf(tiled, path)
    doc = pdf.read_print_pdf(path)
    layout = pdf.print_layout(tiled)
    rows, columns = layout[0].rows, layout[0].columns
    assert rows * columns == len(doc.pages) == 8 and rows > 1 and columns > 1
    # the tiles cover the drawing: every outline and label box
    outlines, _, _, _, labels = sheet_content(tiled, 0, DxfOptions())
    cover = shapely.union_all([shapely.box(*p.tile_mm) for p in doc.pages])
    assert cover.buffer(1e-9).covers(shapely.union_all(list(outlines) + list(label_boxes(labels))))
    # fewer pages the other way up would not do: each orientation's count in closed form
    x0, y0, x1, y1 = shapely.total_bounds(list(outlines) + list(label_boxes(labels)))
    need = lambda extent, span: 1 if extent + 6.0 <= span else math.ceil((extent + 6.0 - 10.0) / (span - 10.0))
    counts = [need(x1 - x0, w - 20.0) * need(y1 - y0, h - 50.0) for w, h in ((210.0, 297.0), (297.0, 210.0))]
    assert len(doc.pages) == min(counts)
    at = {(t.row, t.column): p for t, p in zip(layout, doc.pages)}
    seams = 0
    for (r, c), a in at.items():
        for (rr, cc), axis in (((r, c + 1), 0), ((r + 1, c), 1)):
            if (rr, cc) not in at:
                continue
            b = at[rr, cc]
            overlap = shapely.box(*a.tile_mm).intersection(shapely.box(*b.tile_mm))
            lo, hi = np.reshape(overlap.bounds, (2, 2))
            assert hi[axis] - lo[axis] == pytest.approx(10.0, abs=1e-9)
            inside = lambda m: m[np.all((m >= lo - 1e-9) & (m <= hi + 1e-9), axis=1)]
            ma, mb = (np.array(sorted(map(tuple, inside(p.marks)))) for p in (a, b))
            assert len(ma) >= 2 and ma.shape == mb.shape
            np.testing.assert_allclose(ma, mb, rtol=0, atol=1e-9)    # the same sheet position on both pages
            seams += 1
    assert seams == rows * (columns - 1) + columns * (rows - 1)
    # a crease in an overlap is drawn on both pages, with the same numbers
    keys = [{tuple(s.ravel()) for s in p.segments["mountain"]} for p in doc.pages]
    assert any(keys[i] & keys[j] for i in range(len(keys)) for j in range(i + 1, len(keys)))


def test_pages_of_several_sheets_are_labelled_per_sheet(tmp_path):
    t = cko.solve(surface_spec("f8a", FIG8A, 3, 8)).tessellation
    cp = cko.crease_pattern(t, scale_mm=12.0, sheet_mm=(400.0, 300.0))
    path = tmp_path / "cp.pdf"
    w = pdf.write_print_pdf(cp, path)
    assert any(c.name.startswith("sheet 2: ") for c in w.checks)
    layout = pdf.print_layout(cp)
    assert cp.sheets == 2 and len(layout) > cp.sheets
    reader = PdfReader(path)
    for k, (page, tile) in enumerate(zip(reader.pages, layout)):
        assert (f"sheet {tile.sheet + 1} of 2, page {tile.row}-{tile.column} ({k + 1} of {len(layout)})"
                in page.extract_text())


def _damaged(monkeypatch, pattern, page, change, paper="A4"):
    """The bytes of ``pattern``'s PDF with page ``page``'s content changed by ``change(text) -> text``."""
    real = pdf._pdf_file

    def bad(contents, sizes, title):
        contents = list(contents)
        new = change(contents[page])
        assert new != contents[page]
        contents[page] = new
        return real(contents, sizes, title)

    with monkeypatch.context() as m:
        m.setattr(pdf, "_pdf_file", bad)
        return pdf.print_pdf(pattern, paper=paper)


def _failed(tmp_path, data, pattern, paper="A4"):
    path = tmp_path / "bad.pdf"
    path.write_bytes(data)
    return [c.name for c in pdf.verify_print_pdf(path, pattern, paper) if not c.passed]


_MOUNTAIN = pdf._stroke_style("mountain")
_SEGMENT = r"[-0-9.]+ [-0-9.]+ m [-0-9.]+ [-0-9.]+ l\n"


def _first_mountain_segment(text):
    return re.match(_SEGMENT, text.split(_MOUNTAIN)[-1]).group(0)         # the drawing's (the legend's first)


def _move_first_label(text):
    band, drawing = text.split(" re W n", 1)
    tm = re.search(r"BT /F1 \S+ Tf \S+ \S+ \S+ \S+ \S+ (\S+) Tm", drawing)
    moved = tm.group(0).replace(f" {tm.group(1)} Tm", f" {float(tm.group(1)) + 3.0:.6f} Tm")
    return band + " re W n" + drawing.replace(tm.group(0), moved, 1)


def test_damage_is_caught(strips, tiled, tmp_path, monkeypatch):
    good = tmp_path / "good.pdf"
    good.write_bytes(pdf.print_pdf(strips))
    assert all(c.passed for c in pdf.verify_print_pdf(good, strips, "A4"))
    # a crease dropped, or drawn twice, on a sheet of one page
    dropped = _damaged(monkeypatch, strips, 0, lambda t: t.replace(_first_mountain_segment(t), "", 1))
    assert any("creases on their layer" in n for n in _failed(tmp_path, dropped, strips))
    twice = _damaged(monkeypatch, strips, 0, lambda t: t.replace(_first_mountain_segment(t),
                                                                  2 * _first_mountain_segment(t), 1))
    assert any("drawn once" in n for n in _failed(tmp_path, twice, strips))
    # a wrong page size (the same number of bytes: the cross-reference table stays right)
    a4 = good.read_bytes()
    wide = a4.replace(b"[0 0 595.2755905511812 ", b"[0 0 612.0000000000000 ", 1)
    assert wide != a4
    assert any("PDF pages 210 x 297 mm" in n for n in _failed(tmp_path, wide, strips))
    # the 10 mm square drawn 10.1 mm wide
    square = _damaged(monkeypatch, strips, 1, lambda t: t.replace(" 10 10 re", " 10.1 10 re", 1))
    assert any("calibration squares" in n for n in _failed(tmp_path, square, strips))
    # the drawing scaled by 0.1 %
    scaled = _damaged(monkeypatch, strips, 0, lambda t: re.sub(r"\n1 0 0 1 ", "\n1.001 0 0 1.001 ", t, count=1))
    assert any("1:1" in n for n in _failed(tmp_path, scaled, strips))
    # a label moved 3 mm off its place (its box is 2.5 mm tall)
    moved = _damaged(monkeypatch, strips, 0, _move_first_label)
    assert any("labels drawn, each inside its box" in n for n in _failed(tmp_path, moved, strips))
    # truncated: a failed re-read, not an exception
    (tmp_path / "cut.pdf").write_bytes(a4[: len(a4) // 2])
    checks = pdf.verify_print_pdf(tmp_path / "cut.pdf", strips, "A4")
    assert len(checks) == 1 and not checks[0].passed and "re-read" in checks[0].name


def test_damage_on_one_page_of_a_seam_is_caught(tiled, tmp_path, monkeypatch):
    doc_path = tmp_path / "good.pdf"
    doc_path.write_bytes(pdf.print_pdf(tiled))
    doc = pdf.read_print_pdf(doc_path)
    # a crease in an overlap dropped from one of its two pages: the union still has it, the page does not
    keys = [{tuple(s.ravel()) for s in p.segments["mountain"]} for p in doc.pages]
    page, shared = next((i, sorted(keys[i] & keys[j])[0]) for i in range(len(keys)) for j in range(len(keys))
                        if i != j and keys[i] & keys[j])
    line = "{} {} m {} {} l\n".format(*(f"{v:.10f}" for v in shared))
    dropped = _damaged(monkeypatch, tiled, page, lambda t: t.replace(line, "", 1))
    assert any("draw what meets their tile" in n for n in _failed(tmp_path, dropped, tiled))
    # a registration mark dropped from one page of its seam
    mark = r"[-0-9.]+ [-0-9.]+ m (?:[-0-9. ]+ c ){4}h\n"
    no_mark = _damaged(monkeypatch, tiled, 0, lambda t: re.sub(mark, "", t, count=1))
    assert any("seams" in n for n in _failed(tmp_path, no_mark, tiled))


def test_write_never_leaves_a_bad_file(strips, tmp_path, monkeypatch):
    real = pdf._pdf_file
    monkeypatch.setattr(pdf, "_pdf_file", lambda c, s, t: real([x.replace(" 10 10 re", " 11 10 re") for x in c], s, t))
    with pytest.raises(VerificationError, match="PDF verification failed: .*calibration squares"):
        pdf.write_print_pdf(strips, tmp_path / "cp.pdf")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("paper", ["A3", "legal", "", None, 4, ["A4"]])
def test_an_unknown_paper_is_refused_naming_the_option_and_the_choices(strips, tmp_path, paper):
    for call in (lambda: pdf.print_pdf(strips, paper=paper), lambda: pdf.print_layout(strips, paper),
                 lambda: pdf.write_print_pdf(strips, tmp_path / "cp.pdf", paper=paper)):
        with pytest.raises(FabricationError, match=r"option 'paper' must be one of A4, letter, got "):
            call()
    assert list(tmp_path.iterdir()) == []


def test_a_flat_crease_is_dotted_grey_and_in_the_legend(strips, tmp_path):
    """A crease on NOTES (here a crease made flat: fold angle 0) is drawn in the notes style and re-read there."""
    flat = copy.deepcopy(strips)
    piece = next(p for p in flat.pieces if p.sheet == 0)
    edge = int(np.flatnonzero(~piece.boundary)[0])
    piece.fold_angle[edge] = 0.0
    path = tmp_path / "cp.pdf"
    pdf.write_print_pdf(flat, path)
    doc = pdf.read_print_pdf(path)
    assert len(doc.pages[0].segments["notes"]) == 1 and "notes" in doc.pages[0].legend
    length = np.linalg.norm(np.diff(doc.pages[0].segments["notes"][0], axis=0))
    assert length == pytest.approx(piece.design_length[edge], abs=tol.DXF_LENGTH_ATOL_MM)
    assert "flat (no fold)" in PdfReader(path).pages[0].extract_text()


def test_the_format_writer_writes_one_file_on_the_jobs_paper(strips, tmp_path):
    t = cko.solve(surface_spec("f8a", FIG8A, 3, 8)).tessellation
    options = cko.FabricationOptions(scale_mm=5.0, sheet_mm=(200.0, 150.0), solid="none", paper="letter")
    job = FabricationJob(t, strips, None, "strips (f8a) é", 5.0, 1, options)
    w = pdf.write(job, tmp_path)
    assert [os.path.basename(p) for p in w.paths] == ["crease_pattern.pdf"] == os.listdir(tmp_path)
    assert all(c.passed and c.name.startswith("crease_pattern.pdf: ") for c in w.checks)
    assert any("2 letter pages" in n for n in w.notes)
    reader = PdfReader(tmp_path / "crease_pattern.pdf")
    assert reader.metadata.title == "cko strips (f8a) é: 5 mm per unit"
    assert "cko strips (f8a) é: 5 mm per unit; sheet 2 of 2" in reader.pages[1].extract_text()
    for page in reader.pages:
        size = (float(page.mediabox.width), float(page.mediabox.height))
        assert size in [pytest.approx(PAPERS_PT["letter"], abs=1e-3),
                        pytest.approx(PAPERS_PT["letter"][::-1], abs=1e-3)]


def test_an_untrusted_title_is_written_safely_and_shortened_on_the_page(strips, tmp_path):
    title = "cko (a) \\ b) é ∑ \x00 " + "long name " * 500
    path = tmp_path / "cp.pdf"
    w = pdf.write_print_pdf(strips, path, title=title)
    assert all(c.passed for c in w.checks)
    reader = PdfReader(path)
    assert reader.metadata.title == title                      # the whole title, UTF-16
    text = reader.pages[0].extract_text()
    line = next(x for x in text.splitlines() if x.endswith("sheet 1 of 2, page 1-1 (1 of 2)"))
    assert line.startswith("...") and "name long name" in line and len(line) < 200   # cut at its start to fit
