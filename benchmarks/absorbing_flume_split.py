"""The absorbing paddle's reflective flume (`tests/test_waves.py`) with a row of gauges:
per 2 s window the mid gauge's wave height (the test's figure), the first harmonic split
into the wave going to the wall and the one coming back (Mansard & Funke over 11 gauges
0.6 to 2.6 m), their ratio, the piston's mean position, the gauges' mean level and the
liquid volume (issue 15 item 3: what the height's easing down is).

    python benchmarks/absorbing_flume_split.py [T_END] [SEED] [KEY=VALUE ...]
    python benchmarks/absorbing_flume_split.py 30 0

The gauges only read the surface, so the run is the test's run at that seed.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from picin_rs import Scene, run  # noqa: E402
from picin_rs.analysis import harmonics, incident_and_reflected, wave_height, wave_number  # noqa: E402
from test_waves import reflective_flume  # noqa: E402

DEPTH, PERIOD, MID = 0.3, 1.0, 1.5
ROW = np.round(np.arange(0.6, 2.61, 0.2), 3)


def main() -> None:
    t_end = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    data = reflective_flume(True, t_end, seed).data
    data["gauge"] = [{"name": "mid", "x": MID}] + [{"name": f"row{i}", "x": float(x)} for i, x in enumerate(ROW)]
    ts = run(Scene.from_dict(data, sys.argv[3:])).timeseries
    k = float(wave_number(PERIOD, DEPTH))
    t = ts["t"]
    print(f"seed {seed}, {' '.join(sys.argv[3:]) or 'defaults'}: k = {k:.4f} rad/m, first harmonic at x = {MID} m")
    print("  t (s)  H mid (m)  to wall (mm)  back (mm)  back/to  piston mean (mm)  mean level (mm)  volume")
    for start in np.arange(4.0, t_end - 1.0, 2.0):
        rows = (t >= start) & (t < start + 2.0)
        z = [harmonics(t[rows], ts[f"row{i}.surface"][rows] - DEPTH, PERIOD, 1)[0] for i in range(len(ROW))]
        to_wall, back, _ = incident_and_reflected(ROW, z, k, x0=MID)
        height = wave_height(t, ts["mid.surface"], t_start=start, t_end=start + 2.0, method="crest_trough", period=PERIOD)
        level = np.mean([ts[f"row{i}.surface"][rows].mean() - DEPTH for i in range(len(ROW))])
        volume = ts["fluid.volume"][rows].mean() / ts["fluid.volume"][0] - 1
        print(f"  {start:5.1f}  {height:.4f}     {1e3 * abs(to_wall):7.3f}     {1e3 * abs(back):7.3f}    "
              f"{abs(back) / abs(to_wall):.3f}    {1e3 * ts['paddle.x'][rows].mean():+8.2f}        "
              f"{1e3 * level:+7.3f}      {volume:+.3%}", flush=True)


if __name__ == "__main__":
    main()
