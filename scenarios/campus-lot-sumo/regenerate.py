#!/usr/bin/env python3
"""Regenerates the SUMO files of campus-lot-sumo: the network (netconvert) and one route file
per day type. Run from this folder with SUMO_HOME set:

    python3 regenerate.py

The network is the campus lot's gate: an entry road and an exit road, each with a 4 m bump
edge (speed limit 3.6 m/s, so cars cross at 7-9 mph) where the harvester sits. Demand follows
the hourly profiles and volumes of scenarios/campus-lot (Poisson departures per hour)."""

import os
import subprocess

HOURS = {
    "office-arrivals": [0, 0, 0, 0, 0.1, 0.5, 3, 14, 22, 9, 4, 3, 6, 5, 3, 2, 1.5, 1, 0.8, 0.5, 0.4, 0.2, 0.1, 0],
    "office-departures": [0, 0, 0, 0, 0, 0.1, 0.3, 0.8, 1, 1.5, 2, 4, 6, 4, 3, 6, 17, 20, 8, 3, 1.5, 0.8, 0.4, 0.1],
    "weekend": [0.1, 0, 0, 0, 0, 0.1, 0.3, 0.8, 1.5, 2.5, 3.5, 4, 4, 4, 3.5, 3, 2.5, 2, 1.5, 1, 0.7, 0.4, 0.2, 0.1],
}
# Day type: (vehicles per day per direction, profile in, profile out)
DAYS = {
    "weekday": (340, "office-arrivals", "office-departures"),
    "saturday": (40, "weekend", "weekend"),
    "quiet": (14, "weekend", "weekend"),
}
VTYPES = """    <vTypeDistribution id="mix">
        <vType id="small" vClass="passenger" length="3.8" mass="950" probability="0.04"/>
        <vType id="sedan" vClass="passenger" length="4.6" mass="1200" probability="0.42"/>
        <vType id="midsize" vClass="passenger" length="4.9" mass="1450" probability="0.20"/>
        <vType id="suv" vClass="passenger" length="4.8" mass="1800" guiShape="passenger/van" probability="0.22"/>
        <vType id="pickup" vClass="passenger" length="5.6" mass="2100" guiShape="delivery" probability="0.10"/>
        <vType id="moto" vClass="motorcycle" length="2.2" probability="0.02"/>
    </vTypeDistribution>
"""


def network():
    with open("campus.nod.xml", "w") as f:
        f.write('<nodes>\n    <node id="road" x="0" y="0"/>\n    <node id="lot" x="150" y="0"/>\n</nodes>\n')
    with open("campus.edg.xml", "w") as f:
        f.write(
            "<edges>\n"
            '    <edge id="entry" from="road" to="lot" numLanes="1" speed="8.33">\n'
            '        <split pos="98" speed="3.6"/>\n        <split pos="102" speed="8.33"/>\n    </edge>\n'
            '    <edge id="exit" from="lot" to="road" numLanes="1" speed="8.33">\n'
            '        <split pos="48" speed="3.6"/>\n        <split pos="52" speed="8.33"/>\n    </edge>\n'
            "</edges>\n"
        )
    netconvert = os.path.join(os.environ["SUMO_HOME"], "bin", "netconvert")
    subprocess.run([netconvert, "-n", "campus.nod.xml", "-e", "campus.edg.xml", "-o", "campus.net.xml",
                    "--no-turnarounds", "--output.street-names", "false"], check=True)


def flows(prefix, route, per_day, profile):
    weights = HOURS[profile]
    total = sum(weights)
    out = []
    for hour, w in enumerate(weights):
        rate = per_day * w / total / 3600.0  # vehicles per second
        if rate > 0:
            out.append(f'    <flow id="{prefix}{hour:02d}" type="mix" route="{route}" begin="{hour * 3600}" '
                       f'end="{(hour + 1) * 3600}" period="exp({rate:.8f})" departSpeed="max"/>\n')
    return out


def routes():
    for day, (per_day, profile_in, profile_out) in DAYS.items():
        lines = flows("in_", "in", per_day, profile_in) + flows("out_", "out", per_day, profile_out)
        lines.sort(key=lambda l: float(l.split('begin="')[1].split('"')[0]))
        with open(f"{day}.rou.xml", "w") as f:
            f.write("<routes>\n" + VTYPES)
            f.write('    <route id="in" edges="entry entry.98 entry.102"/>\n')
            f.write('    <route id="out" edges="exit exit.48 exit.52"/>\n')
            f.writelines(lines)
            f.write("</routes>\n")


if __name__ == "__main__":
    network()
    routes()
