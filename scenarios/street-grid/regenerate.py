#!/usr/bin/env python3
"""Regenerates the SUMO files of street-grid: a 4 x 4 grid of 150 m blocks (50 km/h, one lane
each way) from netgenerate, and one day of trips per day type from SUMO's randomTrips.py with
the hourly profile of an urban street. Run from this folder with SUMO_HOME set:

    python3 regenerate.py

The bumps are not in this network: the scenario's `[sumo] bumps` writes them in at run time."""

import os
import subprocess
import sys
import tempfile

HOME = os.environ["SUMO_HOME"]
URBAN = [0.8, 0.5, 0.4, 0.4, 0.6, 1.5, 3.5, 6, 6.5, 5, 4.5, 4.8, 5.2, 5, 5, 5.5, 6.5, 7, 6, 4.5, 3.5, 2.8, 2, 1.3]
WEEKEND = [0.1, 0, 0, 0, 0, 0.1, 0.3, 0.8, 1.5, 2.5, 3.5, 4, 4, 4, 3.5, 3, 2.5, 2, 1.5, 1, 0.7, 0.4, 0.2, 0.1]
DAYS = {"weekday": (3000, URBAN, 1), "weekend": (1800, WEEKEND, 1000)}
VTYPES = """    <vTypeDistribution id="mix">
        <vType id="small" vClass="passenger" length="3.8" mass="950" probability="0.08"/>
        <vType id="sedan" vClass="passenger" length="4.6" mass="1200" probability="0.45"/>
        <vType id="midsize" vClass="passenger" length="4.9" mass="1450" probability="0.18"/>
        <vType id="suv" vClass="passenger" length="4.8" mass="1800" guiShape="passenger/van" probability="0.18"/>
        <vType id="van" vClass="delivery" length="6.5" probability="0.06"/>
        <vType id="citybus" vClass="bus" length="12" probability="0.02"/>
        <vType id="moto" vClass="motorcycle" length="2.2" probability="0.03"/>
    </vTypeDistribution>
"""


def network():
    subprocess.run([os.path.join(HOME, "bin", "netgenerate"), "--grid", "--grid.number", "4", "--grid.length", "150",
                    "--default.speed", "13.89", "--default.lanenumber", "1", "--no-turnarounds", "true",
                    "-o", "grid.net.xml"], check=True)


def trips(day, per_day, weights, seed):
    total = sum(weights)
    lines = []
    with tempfile.TemporaryDirectory() as tmp:
        for hour, w in enumerate(weights):
            n = per_day * w / total
            if n <= 0:
                continue
            out = os.path.join(tmp, f"{hour}.trips.xml")
            subprocess.run([sys.executable, os.path.join(HOME, "tools", "randomTrips.py"), "-n", os.path.abspath("grid.net.xml"),
                            "-b", str(hour * 3600), "-e", str((hour + 1) * 3600), "-p", f"{3600.0 / n:.4f}",
                            "--seed", str(seed + hour), "--prefix", f"{day}{hour:02d}_", "--fringe-factor", "5",
                            "--min-distance", "300", "--trip-attributes", 'type="mix"', "-o", out],
                           check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp)
            with open(out) as f:
                lines += [l for l in f if l.strip().startswith("<trip ")]
    with open(f"{day}.rou.xml", "w") as f:
        f.write("<routes>\n" + VTYPES)
        f.writelines(lines)
        f.write("</routes>\n")


if __name__ == "__main__":
    network()
    for day, (per_day, weights, seed) in DAYS.items():
        trips(day, per_day, weights, seed)
