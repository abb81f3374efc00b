"""CI check of `dhis report` output: every expected figure exists and is a valid, non-empty image,
and the reports link them. Standard library only (PNG header and XML parsing).

usage: check_report.py REPORT_DIR
"""

import struct
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

FIGURES = [f"fig{n:02d}" for n in range(5, 14)]


def check_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    assert data[12:16] == b"IHDR", f"{path}: no IHDR chunk"
    width, height = struct.unpack(">II", data[16:24])
    assert width >= 600 and height >= 400, f"{path}: {width}x{height} is too small to read"
    assert b"IEND" in data[-12:], f"{path}: truncated (no IEND)"
    # A blank canvas of this size compresses to a few kB.
    assert len(data) > 30_000, f"{path}: {len(data)} bytes, nearly empty"


def check_svg(path: Path) -> None:
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg"), f"{path}: root element is {root.tag}"
    ns = "{http://www.w3.org/2000/svg}"
    texts = root.findall(f".//{ns}text")
    shapes = root.findall(f".//{ns}polyline") + root.findall(f".//{ns}rect") + root.findall(f".//{ns}line")
    assert len(texts) > 20 and len(shapes) > 20, f"{path}: {len(texts)} texts, {len(shapes)} shapes"


def main() -> None:
    out = Path(sys.argv[1])
    for fig in FIGURES:
        check_png(out / f"{fig}.png")
        check_svg(out / f"{fig}.svg")
    md = (out / "report.md").read_text(encoding="utf-8")
    html = (out / "report.html").read_text(encoding="utf-8")
    for fig in FIGURES:
        assert f"]({fig}.png)" in md, f"report.md does not show {fig}.png"
    assert html.count("<svg") == len(FIGURES), "report.html does not inline every figure"
    print(f"report: {len(FIGURES)} figures as PNG and SVG, report.md and report.html are valid")


main()
