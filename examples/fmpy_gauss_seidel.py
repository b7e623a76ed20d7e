#!/usr/bin/env python3
"""Drive hotbed's two FMUs with fmpy under the Gauss-Seidel scheme (DEM first, then gas).

    python examples/fmpy_gauss_seidel.py fmus/hotbed_gas.fmu fmus/hotbed_dem.fmu \
        --t-end 0.01 --out result.json

Fields are moved with the raw fmi2GetReal / fmi2SetReal on numpy arrays: one call per block.
(fmpy's list-based getReal/setReal builds a Python list per call and is ~150 times slower on
10^4-element blocks.) Blocks are found by base name: `porosity[0]`, `porosity[1]`, ... have
consecutive value references, one per grid cell (i fastest, then j, then k).
"""
import argparse
import ctypes
import json
import re
import sys

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

ELEMENT = re.compile(r"^(.*)\[(\d+)\]$")


def blocks(md):
    """Real variables grouped by base name: name -> (causality, value references)."""
    out = {}
    for v in md.modelVariables:
        if v.type != "Real":
            continue
        m = ELEMENT.match(v.name)
        base = m.group(1) if m else v.name
        out.setdefault(base, (v.causality, []))[1].append(v.valueReference)
    return {k: (c, np.array(vrs, dtype=np.uint32)) for k, (c, vrs) in out.items()}


class Unit:
    def __init__(self, path, name):
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate()
        self.blocks = blocks(self.md)
        self.by_name = {v.name: v for v in self.md.modelVariables}

    def get(self, name):
        vrs = self.blocks[name][1]
        out = np.zeros(len(vrs))
        status = self.fmu.fmi2GetReal(
            self.fmu.component,
            vrs.ctypes.data_as(ctypes.POINTER(fmi2ValueReference)),
            len(vrs),
            out.ctypes.data_as(ctypes.POINTER(fmi2Real)),
        )
        if status != 0:
            raise RuntimeError(f"fmi2GetReal({name}) returned {status}")
        return out

    def set(self, name, values):
        vrs = self.blocks[name][1]
        values = np.ascontiguousarray(values, dtype=np.float64)
        status = self.fmu.fmi2SetReal(
            self.fmu.component,
            vrs.ctypes.data_as(ctypes.POINTER(fmi2ValueReference)),
            len(vrs),
            values.ctypes.data_as(ctypes.POINTER(fmi2Real)),
        )
        if status != 0:
            raise RuntimeError(f"fmi2SetReal({name}) returned {status}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("gas_fmu")
    ap.add_argument("dem_fmu")
    ap.add_argument("--t-end", type=float, default=0.01)
    ap.add_argument("--step", type=float, default=None, help="macro step (default: the FMU's)")
    ap.add_argument("--out", default="fmpy_result.json")
    a = ap.parse_args()

    gas, dem = Unit(a.gas_fmu, "gas"), Unit(a.dem_fmu, "dem")
    h = a.step or float(gas.md.defaultExperiment.stepSize)
    for u in (gas, dem):
        u.fmu.setupExperiment(startTime=0.0, stopTime=a.t_end)
        u.fmu.enterInitializationMode()
        u.fmu.exitInitializationMode()

    # Links by name: every output block of one unit feeding the input block of the other.
    def links(src, dst):
        return [n for n, (c, _) in src.blocks.items() if c == "output"
                and n in dst.blocks and dst.blocks[n][0] == "input"]

    gas_to_dem, dem_to_gas = links(gas, dem), links(dem, gas)
    n = int(round(a.t_end / h))
    for k in range(n):
        t = k * h
        for name in gas_to_dem:
            dem.set(name, gas.get(name))
        dem.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        for name in dem_to_gas:
            gas.set(name, dem.get(name))
        gas.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    result = {"t": n * h, "steps": n}
    for name in ("porosity", "heat_source", "heat_coeff"):
        result[name] = dem.get(name).tolist()
    for name in ("T_gas", "p_gas", "u_gas_z"):
        result[name] = gas.get(name).tolist()
    for u in (gas, dem):
        u.fmu.terminate()
        u.fmu.freeInstance()
    with open(a.out, "w") as f:
        json.dump(result, f)
    print(f"fmpy: {n} Gauss-Seidel steps of {h} s; fields written to {a.out}")


if __name__ == "__main__":
    sys.exit(main())
