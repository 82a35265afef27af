"""Printed sheets: exact physical size, faithful profile, pages, and clear errors."""
from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
import zlib

import numpy as np
import pytest

from hri_sim.tags import DEFAULT_FAMILY
from hri_sim.tags.printing import (
    MIN_DIAMETER_MM,
    card_half_side,
    code_profile_samples,
    max_diameter_mm,
    page_paths,
    print_sheet,
    sheet_layout,
    svg_gradient_stops,
)

SVG_NS = {"s": "http://www.w3.org/2000/svg"}
PT_PER_MM = 72.0 / 25.4



def _raster(path, dpi: float) -> np.ndarray:
    """Page 1 of the PDF at ``path`` rasterised by PDFium (Chromium's PDF renderer, through
    pypdfium2) in grey at ``dpi``, as a viewer or printer driver would."""
    import pypdfium2 as pdfium

    pdf = pdfium.PdfDocument(path)
    try:
        img = pdf[0].render(scale=dpi / 72, grayscale=True).to_numpy()
    finally:
        pdf.close()
    return np.ascontiguousarray(img[..., 0] if img.ndim == 3 else img)

def _svg_root(path):
    return ET.parse(path).getroot()


def _mm_per_user_unit(root) -> float:
    width_mm = float(root.get("width").removesuffix("mm"))
    vb = [float(x) for x in root.get("viewBox").split()]
    return width_mm / vb[2]


def test_svg_disc_measures_its_diameter(tmp_path):
    out = tmp_path / "big.svg"
    assert print_sheet([210], out, diameter_mm=200, page="A2") == 1
    root = _svg_root(out)
    assert root.get("width") == "420mm" and root.get("height") == "594mm"  # A2
    scale = _mm_per_user_unit(root)
    discs = root.findall(".//s:circle[@class='disc']", SVG_NS)
    assert len(discs) == 1
    assert 2 * float(discs[0].get("r")) * scale == pytest.approx(200.0, abs=0.5)
    assert discs[0].get("fill") == "#000000"  # the rim
    card = root.find(".//s:rect[@class='card']", SVG_NS)
    assert float(card.get("width")) * scale == pytest.approx(2 * card_half_side() * 100.0, abs=1e-3)
    assert card.get("fill") == "#808080"  # surround grey 0.5


def _printed_profile(root, value, rho):
    """Grey in [0, 1] at normalised radii ``rho`` painted by the SVG's black rim disc and its
    code circle's radial gradient (linear between stops, the end stops' greys beyond them)."""
    disc = root.find(f".//s:g[@data-value='{value}']/s:circle[@class='disc']", SVG_NS)
    code = root.find(f".//s:g[@data-value='{value}']/s:circle[@class='code']", SVG_NS)
    assert disc.get("fill") == "#000000" and (disc.get("cx"), disc.get("cy")) == (code.get("cx"), code.get("cy"))
    assert code.get("fill") == f"url(#code-{value})"
    grad = root.find(f".//s:radialGradient[@id='code-{value}']", SVG_NS)
    assert (grad.get("cx"), grad.get("cy"), grad.get("r")) == ("0.5", "0.5", "0.5")  # centre to edge
    stops = grad.findall("s:stop", SVG_NS)
    offsets = np.array([float(st.get("offset")) for st in stops])
    greys = np.array([int(st.get("stop-color")[1:3], 16) / 255.0 for st in stops])
    inner = float(code.get("r")) / float(disc.get("r"))
    return np.where(rho < inner, np.interp(rho / inner, offsets, greys), np.where(rho < 1.0, 0.0, np.nan))


@pytest.mark.parametrize("value", [210, 0, 255, 0b10101010])
def test_svg_profile_carries_the_payload(tmp_path, value):
    out = tmp_path / "t.svg"
    print_sheet([value], out, diameter_mm=80)
    root = _svg_root(out)
    fam = DEFAULT_FAMILY
    # Fit the family's basis to the printed code region, weighting by area (2u du).
    u = (np.arange(20000) + 0.5) / 20000
    printed = _printed_profile(root, value, u * fam.rim_inner)
    X = np.column_stack([np.ones_like(u), fam.basis(u)])
    w = np.sqrt(2 * u)
    beta, *_ = np.linalg.lstsq(X * w[:, None], printed * w, rcond=None)
    assert beta[0] == pytest.approx(fam.grey, abs=0.005)
    # The basis is scaled to each bit's amplitude: the fit is the bits themselves.
    np.testing.assert_allclose(beta[1:], fam.bits_of(value), atol=0.01)
    # The rim is black from rim_inner to 1 and the profile is the family's everywhere, within
    # the 8-bit rounding of the stops.
    rho = np.linspace(0.0, 0.999, 5000)
    np.testing.assert_allclose(_printed_profile(root, value, rho), fam.profile(value, rho), atol=0.6 / 255)


def test_svg_gradient_stops_are_the_profile_samples_at_8_bits():
    for value in (210, 0, 255):
        samples = np.round(code_profile_samples(value) * 255)
        stops = svg_gradient_stops(value)
        offsets = np.array([o for o, _ in stops])
        greys = np.array([g for _, g in stops])
        assert offsets[0] == 0.0 and offsets[-1] == 1.0 and (np.diff(offsets) > 0).all()
        # Leaving out a stop between two of its grey changes nothing: the gradient is the samples.
        u = np.linspace(0.0, 1.0, len(samples))
        np.testing.assert_allclose(np.interp(u, offsets, greys), samples, atol=1e-9)
    assert len(svg_gradient_stops(0)) < 10  # the flat code region of value 0 needs few stops


def _svg_raster(path, dpi: float) -> np.ndarray:
    """The SVG page at ``path`` rasterised by resvg in grey at ``dpi``."""
    import cv2
    import resvg_py

    png = bytes(resvg_py.svg_to_bytes(svg_path=str(path), dpi=dpi, background="#ffffff"))
    return cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_GRAYSCALE)


def test_svg_discs_read_at_48_dpi(tmp_path):
    # 20 mm discs are 38 px across at 48 dpi. Drawn as stacked circles, each circle's edge
    # anti-aliased on its own, 30, 39, 42, 43, 46 and 47 of this page did not read in resvg.
    from hri_sim.tags import TagDetector

    values = list(range(28, 56))
    out = tmp_path / "small.svg"
    assert print_sheet(values, out, diameter_mm=20) == 1
    dpi = 48
    img = _svg_raster(out, dpi)
    layout = sheet_layout(values, diameter_mm=20)
    assert img.shape[1] == round(layout.page_size[0] / 25.4 * dpi)
    found = TagDetector().detect(img)
    px = img.shape[1] / layout.page_size[0]
    for card in layout.cards:
        at = [d for d in found if math.dist(d.center, (card.center[0] * px, card.center[1] * px)) < 2]
        assert [d.value for d in at] == [card.value]
        assert at[0].radius == pytest.approx(10 * px, abs=1)
    assert len(found) == len(values)


def _pdf_pages(data: bytes) -> int:
    return len(re.findall(rb"/Type\s*/Page(?![s\w])", data))


def _pdf_streams(data: bytes):
    """(dictionary, inflated data) of every deflated stream in the PDF."""
    found = []
    for m in re.finditer(rb"stream\r?\n", data):
        end = data.find(b"endstream", m.end())
        head = data[data.rfind(b"obj", 0, m.start()):m.start()]
        try:
            found.append((head, zlib.decompress(data[m.end():end])))
        except zlib.error:
            continue
    return found


def _pdf_contents(data: bytes) -> list[str]:
    """The page content streams of the PDF (its shadings' sampled functions left out)."""
    return [body.decode("latin-1") for head, body in _pdf_streams(data) if b"/FunctionType" not in head]


def _pdf_filled_paths(data: bytes):
    """(fill grey, x-extent pt, y-extent pt) of every filled path in the PDF's content streams."""
    found = []
    for content in _pdf_contents(data):
        grey, pts = None, []
        for tok_line in content.splitlines():
            toks = tok_line.split()
            if not toks:
                continue
            op = toks[-1]
            if op == "g" and len(toks) >= 2:
                grey = float(toks[-2])
            if op in ("m", "l", "c"):
                nums = [float(t) for t in toks[:-1]]
                pts.extend(zip(nums[0::2], nums[1::2]))
            elif op == "f" and pts:
                p = np.array(pts)
                found.append((grey, np.ptp(p[:, 0]), np.ptp(p[:, 1])))
                pts = []
            elif op in ("S", "n"):
                pts = []
    return found


def _pdf_clip_circles(content: str):
    """(x-extent pt, y-extent pt) of every clip path (``W n``) in a content stream."""
    found, pts = [], []
    for line in content.splitlines():
        toks = line.split()
        if toks and toks[-1] in ("m", "l", "c"):
            pts.extend(zip(map(float, toks[:-1:2]), map(float, toks[1:-1:2])))
        elif toks[-2:] == ["W", "n"]:
            p = np.array(pts)
            found.append((np.ptp(p[:, 0]), np.ptp(p[:, 1])))
            pts = []
        elif toks and toks[-1] in ("f", "S"):
            pts = []
    return found


def test_pdf_page_size_and_disc_size(tmp_path):
    out = tmp_path / "big.pdf"
    assert print_sheet([210], out, diameter_mm=200, page="A2") == 1
    data = out.read_bytes()
    box = [float(x) for x in re.search(rb"/MediaBox\s*\[([^\]]*)\]", data).group(1).split()]
    assert box[2] == pytest.approx(420 * PT_PER_MM, abs=0.01)  # A2
    assert box[3] == pytest.approx(594 * PT_PER_MM, abs=0.01)
    black = [p for p in _pdf_filled_paths(data) if p[0] == 0.0]
    assert len(black) == 1  # the rim disc (text is drawn with glyphs, not paths)
    _, w_pt, h_pt = black[0]
    assert w_pt / PT_PER_MM == pytest.approx(200.0, abs=0.5)
    assert h_pt / PT_PER_MM == pytest.approx(200.0, abs=0.5)


def test_pdf_code_region_is_one_shading_of_the_profile(tmp_path):
    out = tmp_path / "s.pdf"
    values = [210, 0, 210, 255]
    print_sheet(values, out, diameter_mm=80, page="A3")
    data = out.read_bytes()
    (content,) = _pdf_contents(data)
    # One shading painted per card, clipped to the code region's circle (rim_inner of the disc).
    assert len(re.findall(r"^/Sh\d+ sh$", content, re.MULTILINE)) == len(values)
    clips = _pdf_clip_circles(content)
    assert len(clips) == len(values)
    for w_pt, h_pt in clips:
        assert w_pt / PT_PER_MM == pytest.approx(80 * DEFAULT_FAMILY.rim_inner, abs=1e-3)
        assert h_pt / PT_PER_MM == pytest.approx(80 * DEFAULT_FAMILY.rim_inner, abs=1e-3)
    # One shading per distinct value; its sampled function is the profile, 16 bits deep.
    assert len(re.findall(rb"/ShadingType 3 ", data)) == 3
    functions = [(head, body) for head, body in _pdf_streams(data) if b"/FunctionType 0" in head]
    assert len(functions) == 3
    fam = DEFAULT_FAMILY
    for (head, body), value in zip(functions, [210, 0, 255]):
        n = int(re.search(rb"/Size \[(\d+)\]", head).group(1))
        samples = np.frombuffer(body, ">u2") / 65535.0
        assert samples.size == n >= 64 * fam.frequencies.max()
        np.testing.assert_allclose(samples, code_profile_samples(value), atol=1 / 65535)
        u = np.linspace(0.0, 1.0, 20001)
        traced = np.interp(u, np.linspace(0.0, 1.0, n), samples)
        exact = fam.profile(value, np.minimum(u * fam.rim_inner, np.nextafter(fam.rim_inner, 0)))
        assert np.abs(traced - exact).max() < 0.05 / 255


def test_pdf_discs_read_at_60_dpi(tmp_path):
    # 20 mm discs are 47 px across at 60 dpi. Drawn as stacked circles, PDFium's blends darkened
    # the code region 1-2 grey levels (3-4 at the centre), and 10, 11, 14 and 15 did not read.
    from hri_sim.tags import TagDetector

    values = [10, 11, 14, 15, 0, 210]
    out = tmp_path / "small.pdf"
    assert print_sheet(values, out, diameter_mm=20, labels=[str(v) for v in values]) == 1
    dpi = 60
    img = _raster(out, dpi)
    found = TagDetector().detect(img)
    layout = sheet_layout(values, diameter_mm=20, labels=[str(v) for v in values])
    px = dpi / 25.4
    for card in layout.cards:
        at = [d for d in found if math.dist(d.center, (card.center[0] * px, card.center[1] * px)) < 2]
        assert [d.value for d in at] == [card.value]
        assert at[0].radius == pytest.approx(10 * px, abs=1)
    assert len(found) == len(values)


def test_pdf_type_is_text_below_each_card(tmp_path):
    import pypdfium2 as pdfium

    out = tmp_path / "l.pdf"
    print_sheet([210, 17], out, diameter_mm=40, labels=["stop", "a(b)\\c"])
    data = out.read_bytes()
    assert b"/BaseFont /Helvetica " in data and b"/BaseFont /Helvetica-Bold " in data
    layout = sheet_layout([210, 17], diameter_mm=40, labels=["stop", "a(b)\\c"])
    pdf = pdfium.PdfDocument(out)
    try:
        page = pdf[0]
        height_pt = page.get_height()
        text = page.get_textpage()
        lines = [" ".join(line.split()) for line in text.get_text_range().splitlines()]  # PDFium: one space
        assert lines == ["stop", "210 11010010 ft8 Ø40 mm", "a(b)\\c", "17 00010001 ft8 Ø40 mm"]
        boxes = [text.get_rect(i) for i in range(text.count_rects())]
    finally:
        pdf.close()
    assert len(boxes) == 4
    for k, card in enumerate(layout.cards):
        bottom_pt = height_pt - (card.center[1] + layout.card_side / 2) * PT_PER_MM
        for left, low, right, top in boxes[2 * k:2 * k + 2]:
            assert top < bottom_pt  # below the card and its cut line
            assert (left + right) / 2 / PT_PER_MM == pytest.approx(card.center[0], abs=0.3)  # centred


def test_pdf_rasterises_at_physical_size(tmp_path):
    out = tmp_path / "big.pdf"
    print_sheet([210], out, diameter_mm=200, page="A2")
    dpi = 100
    img = _raster(out, dpi)
    assert img.shape[0] == pytest.approx(594 / 25.4 * dpi, abs=1)
    assert img.shape[1] == pytest.approx(420 / 25.4 * dpi, abs=1)
    # Only the rim is near black; its extent through the disc centre is the diameter.
    ys, xs = np.nonzero(img < 20)
    card = sheet_layout([210], diameter_mm=200, page="A2")
    below_card = (card.cards[0].center[1] + card.card_side / 2) / 25.4 * dpi
    ys, xs = ys[ys < below_card], xs[ys < below_card]  # leave the type out
    width_mm = (xs.max() - xs.min() + 1) / dpi * 25.4
    height_mm = (ys.max() - ys.min() + 1) / dpi * 25.4
    assert width_mm == pytest.approx(200.0, abs=0.5)
    assert height_mm == pytest.approx(200.0, abs=0.5)
    # The printed greys are the profile's: compare the mean over the inner disc with the family's.
    cy, cx = (ys.max() + ys.min()) / 2, (xs.max() + xs.min()) / 2
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    r = np.hypot(xx - cx, yy - cy) / ((xs.max() - xs.min()) / 2)
    rho = (np.arange(4000) + 0.5) / 4000 * 0.75
    expected = (DEFAULT_FAMILY.profile(210, rho) * rho).sum() / rho.sum()
    assert img[r < 0.75].mean() / 255 == pytest.approx(expected, abs=0.01)


def test_many_tags_make_several_pages(tmp_path):
    values = list(range(40))
    layout = sheet_layout(values, diameter_mm=30)
    assert layout.pages > 1 and layout.columns * layout.rows < 40
    pdf = tmp_path / "many.pdf"
    assert print_sheet(values, pdf, diameter_mm=30) == layout.pages
    assert _pdf_pages(pdf.read_bytes()) == layout.pages
    svg = tmp_path / "many.svg"
    assert print_sheet(values, svg, diameter_mm=30) == layout.pages
    files = page_paths(svg, layout.pages)
    assert files[1].name == "many-2.svg" and all(f.exists() for f in files)
    shown = [int(g.get("data-value")) for f in files for g in _svg_root(f).findall(".//s:g", SVG_NS)]
    assert shown == values
    # The same name again with fewer pages: the earlier sheet's extra pages go (its own files only).
    (tmp_path / "many-9.svg").write_text("<svg/>")
    assert print_sheet(values[:3], svg, diameter_mm=30) == 1
    assert not any(f.exists() for f in files[1:]) and (tmp_path / "many-9.svg").exists()
    (tmp_path / "dir-2.svg").mkdir()
    with pytest.raises(ValueError, match="page 2 of the sheet would be written to .*dir-2.svg'?, which is a directory"):
        print_sheet(values, tmp_path / "dir.svg", diameter_mm=30)
    assert not (tmp_path / "dir.svg").exists()
    # A later page's name taken by a file no sheet wrote: refused, that file and the sheet's first
    # page untouched (the first page's name is the caller's own; the later ones are the sheet's).
    (tmp_path / "logo-2.svg").write_text("<svg>mine</svg>")
    with pytest.raises(ValueError, match=r"page 2 of the sheet would be written to .*logo-2.svg'?, a file that is "
                                         r"not a page of an earlier sheet; move it, or give the sheet another name"):
        print_sheet(values, tmp_path / "logo.svg", diameter_mm=30)
    assert (tmp_path / "logo-2.svg").read_text() == "<svg>mine</svg>" and not (tmp_path / "logo.svg").exists()
    # Cards never overlap and stay inside the printable area.
    half = layout.card_side / 2
    for page in range(layout.pages):
        c = np.array([card.center for card in layout.cards if card.page == page])
        assert (c - half >= 10 - 1e-9).all() and (c[:, 0] + half <= 200 + 1e-9).all()
        d = np.abs(c[:, None, :] - c[None, :, :]).max(-1)
        assert (d[~np.eye(len(c), dtype=bool)] >= layout.card_side).all()


def test_labels_and_value_are_printed_below_the_card(tmp_path):
    out = tmp_path / "l.svg"
    print_sheet([210, 17], out, diameter_mm=40, labels=["stop", "a<b"])
    root = _svg_root(out)
    groups = root.findall(".//s:g", SVG_NS)
    texts = [[t.text for t in g.findall("s:text", SVG_NS)] for g in groups]
    assert texts[0][0] == "stop" and texts[0][1].startswith("210  11010010  ft8")
    assert texts[1][0] == "a<b"
    card = groups[0].find("s:rect[@class='card']", SVG_NS)
    bottom = float(card.get("y")) + float(card.get("height"))
    assert all(float(t.get("y")) > bottom for t in groups[0].findall("s:text", SVG_NS))


def test_same_inputs_same_bytes(tmp_path):
    for name in ("a.pdf", "b.pdf"):
        print_sheet([1, 2, 3], tmp_path / name, diameter_mm=25, labels=["x", "y", "z"])
    assert (tmp_path / "a.pdf").read_bytes() == (tmp_path / "b.pdf").read_bytes()


@pytest.mark.parametrize("kwargs, match", [
    (dict(diameter_mm=0), "diameter_mm must be"),
    (dict(diameter_mm=-5), "diameter_mm must be"),
    (dict(diameter_mm=float("inf")), "diameter_mm must be"),
    (dict(diameter_mm=200), "larger than the printable area of A4"),
    (dict(diameter_mm=20, page="B7"), "page must be one of"),
    (dict(diameter_mm=20, margin_mm=-1), "margin_mm must be"),
    (dict(diameter_mm=20, margin_mm=10 ** 400), "margin_mm must be"),  # an OverflowError before
    (dict(diameter_mm=10 ** 400), "diameter_mm must be"),
    (dict(diameter_mm=20, labels=["a", "b"]), "labels must be"),
])
def test_bad_sheet_parameters(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        print_sheet([3], tmp_path / "x.pdf", **kwargs)
    assert not (tmp_path / "x.pdf").exists()


@pytest.mark.parametrize("values", [[256], [-1], [True], ["7"], [], 7, "12"])
def test_bad_values(tmp_path, values):
    with pytest.raises(ValueError, match="values"):
        print_sheet(values, tmp_path / "x.svg", diameter_mm=20)


@pytest.mark.parametrize("name", ["x.png", "x", "x.pdf.txt"])
def test_bad_suffix_names_it_and_the_allowed_ones(tmp_path, name):
    with pytest.raises(ValueError, match=r"suffix .* not supported; use one of \.pdf, \.svg"):
        print_sheet([3], tmp_path / name, diameter_mm=20)


@pytest.mark.parametrize("diameter", [1e-5, 4.9])
def test_a_disc_too_small_to_print_is_refused(tmp_path, diameter):
    # Before, 1e-5 mm wrote r="0" for every circle.
    with pytest.raises(ValueError, match=r"diameter_mm must be a finite number of millimetres >= 5 "):
        print_sheet([3], tmp_path / "x.svg", diameter_mm=diameter)
    assert not (tmp_path / "x.svg").exists()
    assert print_sheet([3], tmp_path / "x.svg", diameter_mm=MIN_DIAMETER_MM) == 1


def test_a_huge_disc_is_refused_in_a_short_message(tmp_path):
    with pytest.raises(ValueError, match=r"diameter_mm=1e\+300 needs a card 1\.55e\+300 mm square") as err:
        print_sheet([3], tmp_path / "x.svg", diameter_mm=1e300)
    assert len(str(err.value)) < 300


@pytest.mark.parametrize("page", ["A5", "A4", "A2", "letter"])
@pytest.mark.parametrize("labels", [None, ["start"]])
def test_max_diameter_is_the_largest_that_fits_the_page(page, labels):
    top = max_diameter_mm(page, labels=labels is not None)
    layout = sheet_layout([3], diameter_mm=top * (1 - 1e-9), page=page, labels=labels)
    assert layout.pages == 1 and layout.columns == layout.rows == 1
    with pytest.raises(ValueError, match=f"larger than the printable area of {page}"):
        sheet_layout([3], diameter_mm=top * (1 + 1e-6), page=page, labels=labels)
    assert max_diameter_mm(page.lower(), labels=labels is not None) == top
    with pytest.raises(ValueError, match="page must be one of"):
        max_diameter_mm("B7")


def test_an_a4_page_takes_the_cards_the_readme_says(tmp_path, capsys):
    # README, Printing: "an A4 page takes two labelled cards of 60 mm discs, six of 40 mm, twelve
    # of 30 mm", as `hri-sim tag print` lays them out (the value under each card).
    from hri_sim.cli import main

    for d, n in ((60, 2), (40, 6), (30, 12)):
        values = [str(v) for v in range(n + 1)]
        assert main(["tag", "print", *values, "--diameter-mm", str(d), "-o", str(tmp_path / f"s{d}.pdf")]) == 0
        assert f"{n + 1} tag(s) of {d} mm on 2 page(s)" in capsys.readouterr().out, d
        layout = sheet_layout(list(range(n + 1)), diameter_mm=d, labels=values)
        assert layout.columns * layout.rows == n and layout.pages == 2, d
