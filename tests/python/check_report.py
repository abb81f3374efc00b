"""CI check of `dhis report` output: every expected figure exists and is a valid, non-empty image
at a journal size (85 or 178 mm wide, 300 dpi, the PNG's pHYs chunk saying so, the SVG as wide in
millimetres), with no title drawn into it, and the reports link and embed them. Standard library
only (PNG chunks and XML parsing).

usage: check_report.py REPORT_DIR
"""

import re
import struct
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

FIGURES = [f"fig{n:02d}" for n in range(5, 14)]

DPI = 300
# Journal column widths at 300 dpi: single 85 mm, double 178 mm.
WIDTHS_PX = {round(85 / 25.4 * DPI), round(178 / 25.4 * DPI)}
PIXELS_PER_METRE = round(DPI / 0.0254)


def png_chunks(data: bytes):
    i = 8
    while i + 8 <= len(data):
        (length,) = struct.unpack(">I", data[i : i + 4])
        kind = data[i + 4 : i + 8]
        yield kind, data[i + 8 : i + 8 + length]
        i += 12 + length


def check_png(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    assert data[12:16] == b"IHDR", f"{path}: no IHDR chunk"
    width, height = struct.unpack(">II", data[16:24])
    assert width in WIDTHS_PX, f"{path}: {width} px wide, not 85 or 178 mm at {DPI} dpi"
    assert 300 <= height <= 2800, f"{path}: {height} px high"
    chunks = dict(png_chunks(data))
    assert b"pHYs" in chunks, f"{path}: no pHYs chunk (physical resolution)"
    x, y, unit = struct.unpack(">IIB", chunks[b"pHYs"])
    assert (x, y, unit) == (PIXELS_PER_METRE, PIXELS_PER_METRE, 1), f"{path}: pHYs {x}x{y} unit {unit}, not {DPI} dpi"
    assert b"IEND" in data[-12:], f"{path}: truncated (no IEND)"
    # A blank canvas of this size compresses to a few kB.
    assert len(data) > 30_000, f"{path}: {len(data)} bytes, nearly empty"
    return width, height


def check_svg(path: Path, png_size: tuple[int, int]) -> None:
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg"), f"{path}: root element is {root.tag}"
    width, height = png_size
    assert root.get("viewBox") == f"0 0 {width} {height}", f"{path}: viewBox {root.get('viewBox')}"
    mm = re.fullmatch(r"([\d.]+)mm", root.get("width", ""))
    assert mm and abs(float(mm.group(1)) - width * 25.4 / DPI) < 0.01, f"{path}: width {root.get('width')}"
    ns = "{http://www.w3.org/2000/svg}"
    texts = ["".join(t.itertext()) for t in root.iter(f"{ns}text")]
    shapes = root.findall(f".//{ns}polyline") + root.findall(f".//{ns}rect") + root.findall(f".//{ns}line")
    assert len(texts) > 20 and len(shapes) > 20, f"{path}: {len(texts)} texts, {len(shapes)} shapes"
    assert not any(t.startswith("Figure") for t in texts), f"{path}: a title is drawn into the figure"
    # Subscripts are real: smaller, lowered spans.
    assert root.findall(f".//{ns}tspan"), f"{path}: no rich-text spans"


def main() -> None:
    out = Path(sys.argv[1])
    for fig in FIGURES:
        size = check_png(out / f"{fig}.png")
        check_svg(out / f"{fig}.svg", size)
    md = (out / "report.md").read_text(encoding="utf-8")
    html = (out / "report.html").read_text(encoding="utf-8")
    for fig in FIGURES:
        assert f"]({fig}.png)" in md, f"report.md does not show {fig}.png"
        assert f"]({fig}.svg)" in md, f"report.md does not link {fig}.svg"
    assert not re.search(r"\|\s*-?\d+(\.\d+)?e-?\d+\s*\|", md), "report.md has a number in exponent notation"
    assert html.count("<svg") == len(FIGURES), "report.html does not inline every figure"
    assert not re.search(r"""(src|href)="(?!data:|#)""", html), "report.html refers to a file beside it"
    print(f"report: {len(FIGURES)} figures as PNG (300 dpi) and SVG, report.md and report.html are valid")


main()
