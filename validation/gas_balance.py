#!/usr/bin/env python3
"""Where the injected gas goes: bubble, expanded emulsion, or a lifted bed.

Reads the gas VTK frames of finished Scene B runs (`RUN/vtk/gas_*.vtk`, written by
`hotbed run`/`hotbed campaign`; they stay in the campaign folders, too large to commit) and
writes one CSV row per frame and run:

- bed height h (99 % of the solids below it, as the preparation measures it) and the bed's
  rise h - h(0) times the width: the area per unit depth that the bed gained [m2];
- bubble area per unit depth (cells with porosity > 0.75 below the bed surface, the seed's
  threshold) [m2];
- emulsion porosity (mean of the cells <= 0.75 below the surface, less the top two cell layers);
- the injected gas volume per unit depth so far, at the injection temperature and cooled to the
  background's 300 K [m2] (u_inj x nozzle width x min(t, 0.18 s));
- Davidson's 2-D through-flow, 2 u_mf d_b per unit depth [m2/s], at the frame's bubble size.

If the bubble area equals the bed's gain and the emulsion porosity stays at its prepared value,
the bubble grew by lifting the bed above it as a plug rather than by pushing gas into the
emulsion. Usage:

    python3 validation/gas_balance.py OUT.csv RUN_DIR...

Needs numpy. Only reads the runs; writes OUT.csv and prints a summary per run. Rows of runs already
in OUT.csv and not named now are kept (so it can be run once per campaign folder); a named run's
rows are replaced.
"""

import csv
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

NOZZLE_WIDTH = 0.014  # m, seed Section 5
INJECTION_END = 0.18  # s
BUBBLE_EPS = 0.75  # the seed's threshold


def read_gas_vtk(path, wanted=("eps",)):
    text = path.read_text().split("\n")
    t = float(re.search(r"t = ([0-9.eE+-]+)", text[1]).group(1))
    dims = spacing = None
    fields = {}
    i = 0
    while i < len(text):
        line = text[i]
        if line.startswith("DIMENSIONS"):
            dims = [int(v) - 1 for v in line.split()[1:]]
        elif line.startswith("SPACING"):
            spacing = [float(v) for v in line.split()[1:]]
        elif line.startswith("SCALARS"):
            name = line.split()[1]
            n = dims[0] * dims[1] * dims[2]
            if name in wanted:
                vals = np.array([float(v) for v in text[i + 2 : i + 2 + n]])
                fields[name] = vals.reshape(dims[2], dims[1], dims[0])  # [k][j][i]
            i += 1 + n
        i += 1
    return t, dims, spacing, fields


def bed_height(eps, dz):
    # The same definition as the Rust `prepare::bed_height` (the preparation's bed height).
    layer = (1.0 - eps).mean(axis=(1, 2))
    total = layer.sum()
    acc = 0.0
    for k, s in enumerate(layer):
        if acc + s >= 0.99 * total:
            return (k + (0.99 * total - acc) / s) * dz
        acc += s
    return len(layer) * dz


def scene_figures(run):
    """(T_inj [K], u_inj [m/s], u_mf [m/s]) from the run's name and summary.json."""
    m = re.search(r"_d(\d+)_t(\d+)_f([0-9.]+)", run.name)
    t_inj = float(m.group(2))
    flux = float(m.group(3))
    summary = json.loads((run / "summary.json").read_text())
    prep = summary.get("preparation") or {}
    u_mf = prep.get("u_mf_wen_yu_m_s", float("nan"))
    rho_inj = 101325.0 * 0.02896 / (8.314462618 * t_inj)
    return t_inj, flux / rho_inj, u_mf


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out = Path(sys.argv[1])
    rows = []
    for run in map(Path, sys.argv[2:]):
        frames = sorted((run / "vtk").glob("gas_*.vtk"))
        if not frames or not (run / "summary.json").exists():
            # A run still in progress has no summary yet: left for the next update.
            print(f"{run}: skipped (no vtk/gas_*.vtk frames or no summary.json yet)")
            continue
        t_inj, u_inj, u_mf = scene_figures(run)
        h0 = None
        for f in frames:
            t, dims, (dx, dy, dz), fields = read_gas_vtk(f)
            eps = fields["eps"]
            nz, ny, nx = eps.shape
            lx = nx * dx
            h = bed_height(eps, dz)
            if h0 is None:
                h0 = h
            zc = (np.arange(nz) + 0.5) * dz
            below = zc[:, None, None] < h
            bubble = (eps > BUBBLE_EPS) & below
            a_b = bubble.sum() * dx * dz / ny
            emul = (eps <= BUBBLE_EPS) & (zc[:, None, None] < h - 2 * dz)
            e_emul = float(eps[emul].mean()) if emul.any() else float("nan")
            inj = u_inj * NOZZLE_WIDTH * min(t, INJECTION_END)
            d_b = math.sqrt(4 * a_b / math.pi)
            rows.append(
                {
                    "run": run.name,
                    "t_s": round(t, 6),
                    "bed_height_m": round(h, 5),
                    "bed_gain_m2": round((h - h0) * lx, 6),
                    "bubble_area_m2": round(a_b, 6),
                    "emulsion_porosity": round(e_emul, 4),
                    "injected_m2": round(inj, 6),
                    "injected_at_300K_m2": round(inj * 300.0 / t_inj, 6),
                    "davidson_throughflow_m2_per_s": round(2 * u_mf * d_b, 5),
                    "injection_rate_m2_per_s": round(u_inj * NOZZLE_WIDTH, 5),
                }
            )
        mine = [r for r in rows if r["run"] == run.name]
        print(f"{run.name}: u_inj {u_inj:.2f} m/s, u_mf {u_mf:.3f} m/s, h(0) {h0:.4f} m")
        for r in mine:
            if any(abs(r["t_s"] - t) < 1e-3 for t in (0.1, 0.2, 0.3, 0.4)):
                print(
                    f"  t {r['t_s']:.3f}: bubble {r['bubble_area_m2']:.4f} m2, bed gain {r['bed_gain_m2']:.4f} m2, "
                    f"emulsion eps {r['emulsion_porosity']:.3f}, injected {r['injected_m2']:.4f} m2 "
                    f"({r['injected_at_300K_m2']:.4f} at 300 K), Davidson 2 u_mf d_b {r['davidson_throughflow_m2_per_s']:.3f} "
                    f"vs injection {r['injection_rate_m2_per_s']:.3f} m2/s"
                )
    if not rows:
        sys.exit("no run with frames and a summary")
    named = {r["run"] for r in rows}
    if out.exists():
        with out.open(newline="") as fh:
            kept = [r for r in csv.DictReader(fh) if r["run"] not in named]
        rows = kept + rows
    rows.sort(key=lambda r: (r["run"], float(r["t_s"])))
    with out.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
