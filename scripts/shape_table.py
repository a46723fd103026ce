"""Run paper-encircle on spills of other shapes and sizes, given as files, and print the table.

    python scripts/shape_table.py [OUT_DIR]

Writes the outline files (GeoJSON in lon/lat about the lab's Lisbon origin, and CSV in metres),
runs each through ``encircle run paper-encircle --set spill.outline=FILE ...`` (the same code
path as the CLI) and prints the boundary-distance figures of the acceptance.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import shapely

from encircle.cli import app
from encircle.io.outline import WGS84_A, WGS84_E2
from encircle.world.shapes import crescent, elongated, irregular_spill

ORIGIN = (38.765824, -9.092815)  # Doca dos Olivais, the lab's Gazebo world (facts.md)


def enu_to_lonlat(xy):
    lat0, lon0 = ORIGIN
    phi = math.radians(lat0)
    s = math.sin(phi)
    r_m = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s * s) ** 1.5
    r_n = WGS84_A / math.sqrt(1 - WGS84_E2 * s * s)
    lon = lon0 + np.degrees(xy[:, 0] / (r_n * math.cos(phi)))
    lat = lat0 + np.degrees(xy[:, 1] / r_m)
    return np.column_stack((lon, lat))


def write_geojson(path, xy):
    ll = enu_to_lonlat(xy)
    ring = [[float(a), float(b)] for a, b in np.vstack((ll, ll[:1]))]
    feature = {
        "type": "Feature",
        "properties": {},
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    }
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}))


def write_csv(path, xy):
    path.write_text("x,y\n" + "\n".join(f"{a:.3f},{b:.3f}" for a, b in xy) + "\n")


CASES = [
    ("default irregular (built-in)", None, []),
    ("crescent with a deep bay (GeoJSON)", ("crescent.geojson", crescent(32.0, 0.65)), []),
    ("elongated slick (CSV)", ("elongated.csv", elongated(150.0, 28.0, (40.0, -30.0))), []),
    (
        "large irregular, 0.1 m/s drift (GeoJSON)",
        ("large.geojson", irregular_spill(140.0, 90.0, (-60.0, 80.0), crease_depth=0.12)),
        ["world.current=[0.1,0.0]"],
    ),
    ("small irregular (CSV)", ("small.csv", irregular_spill(50.0, 32.0)), []),
]


def main(out=Path("runs/shapes")):
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for label, spec, extra in CASES:
        sets = list(extra)
        perimeter = shapely.LinearRing(irregular_spill()).length
        if spec is not None:
            name, xy = spec
            path = out / name
            (write_geojson if name.endswith(".geojson") else write_csv)(path, xy)
            sets.append(f"spill.outline={path}")
            perimeter = shapely.LinearRing(xy).length
        run_dir = out / label.split(" (")[0].replace(" ", "_").replace(",", "")
        args = ["run", "paper-encircle", "--out", str(run_dir), "-q", "--duration", "3000"]
        for s in sets:
            args += ["--set", s]
        try:
            app(args, standalone_mode=False)
        except SystemExit as exc:
            if exc.code:
                raise
        m = json.loads((run_dir / "metrics.json").read_text())
        v = m["vehicles"]
        rows.append(
            (
                label,
                perimeter,
                m["encircling"]["laps"],
                v["iris"]["boundary_distance_m"]["p95"],
                v["medusa"]["boundary_offset_error_m"]["p95"],
                m["sim_time_s"],
            )
        )
        print(rows[-1], flush=True)
    print(
        "\n| spill | perimeter [m] | laps | drone boundary distance p95 [m] | "
        "ASV offset error p95 [m] | mission [s] |"
    )
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]:.0f} | {r[2]:.2f} | {r[3]:.2f} | {r[4]:.2f} | {r[5]:.0f} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("runs/shapes"))
