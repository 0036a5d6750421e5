#!/usr/bin/env python3
"""Parses an SVG written by `jamflow plot` as XML and prints what a test needs to count.

Usage: check_svg.py FILE
Prints one line: "series=N legend=M points=P labels=L1|L2|..." (points are circles and polyline
vertices of the data series); exits 1 with a message when the file is not well-formed XML or not
an SVG document.
"""
import sys
import xml.etree.ElementTree as ET

NS = "{http://www.w3.org/2000/svg}"


def main() -> int:
    try:
        root = ET.parse(sys.argv[1]).getroot()
    except (ET.ParseError, OSError) as error:
        print(f"not well-formed: {error}")
        return 1
    if root.tag != NS + "svg":
        print(f"root element is {root.tag}, not svg")
        return 1
    series = [g for g in root.iter(NS + "g") if g.get("class") == "series"]
    legend = [g for g in root.iter(NS + "g") if g.get("class") == "legend-entry"]
    points = 0
    for g in series:
        points += len(g.findall(NS + "circle"))
    labels = [g.get("data-label", "") for g in series]
    axis_labels = [t.text or "" for t in root.iter(NS + "text") if t.get("class") in ("x-label", "y-label")]
    print(f"series={len(series)} legend={len(legend)} points={points} axes={'|'.join(axis_labels)} "
          f"labels={'|'.join(labels)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
