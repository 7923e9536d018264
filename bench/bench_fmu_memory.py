"""Benchmark: what the WheelRailTrack FMU costs to instantiate, in time and memory.

The default matrix (24 m/s, dt = 25 us, 1000 x 4001) in the FMU's default precision
(``decimated``: 10.8 MB of resource; ``--precision float64``: 64 MB):

- the CRC-32 of the resource (cosimulation.c's checksum32, slicing by 8) in GB/s, and
  its share of the first instantiation;
- the first and a further instantiation (the weights are loaded, checked and made
  once per process; a further instance of the same file shares them);
- the resident set size (VmRSS) of a fresh process with 1 and with 4 instances, each
  initialized and stepped 10 ms.

    PYTHONPATH=. python bench/bench_fmu_memory.py [--green FILE.npz] [--precision P]

Linux only (/proc/self/status). Timings are wall times on a shared machine.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

_CHILD = r"""
import json, sys, time
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

def rss():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0

unzipdir, k = sys.argv[1], int(sys.argv[2])
md = read_model_description(unzipdir)
before = rss()
fmus, times = [], []
for i in range(k):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="WheelRailTrack",
                    instanceName=f"w{i}")
    start = time.perf_counter()
    fmu.instantiate()
    times.append(time.perf_counter() - start)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)
    fmus.append(fmu)
print(json.dumps({"rss_before_MB": before, "rss_MB": rss(), "instantiate_s": times}))
"""


def crc_throughput(src: Path, n_bytes: int) -> float:
    """GB/s of checksum32 on n_bytes, compiled from fmu/src/cosimulation.c."""
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "config.h"
        config.write_text('#define MODEL_IDENTIFIER "bench"\n#define INSTANTIATION_TOKEN "x"\n')
        lib = Path(tmp) / "crc.so"
        cmd = ["cc", "-std=c11", "-O3", "-fPIC", "-shared", f"-I{tmp}", f"-I{src}",
               "-o", str(lib), str(src / "cosimulation.c")]  # fmt: skip
        # cosimulation.c calls model_* functions: leave them unresolved in a .so
        subprocess.run(cmd, check=True)
        crc = ctypes.CDLL(str(lib), mode=os.RTLD_LAZY).checksum32  # model_* never called
        crc.restype = ctypes.c_uint32
        crc.argtypes = [ctypes.c_uint32, ctypes.c_void_p, ctypes.c_size_t]
        data = np.random.default_rng(0).random(n_bytes // 8)
        crc(0, data.ctypes.data, 64)  # the table
        best = np.inf
        for _ in range(5):
            start = time.perf_counter()
            crc(0, data.ctypes.data, data.nbytes)
            best = min(best, time.perf_counter() - start)
        import zlib

        assert crc(0, data.ctypes.data, data.nbytes) == zlib.crc32(data.tobytes())
    return data.nbytes / best / 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--green", default=None, help="a Green matrix file (default: cached)")
    parser.add_argument("--precision", default=None, help="the FMU's (default: its default)")
    args = parser.parse_args()
    from fmpy import extract

    from wheelrail_ros.fmi.build import build_fmu, default_precision, fmu_source_dir
    from wheelrail_ros.model import parameters
    from wheelrail_ros.model.green_matrix import cached_green_matrix, load_green_matrix

    if args.green:
        green = load_green_matrix(args.green)
    else:
        green = cached_green_matrix(parameters.preset("uic60").track)[0]
    precision = args.precision or default_precision(green)
    with tempfile.TemporaryDirectory() as tmp:
        path = build_fmu(green, Path(tmp) / "WheelRailTrack.fmu", precision=precision)
        unzipdir = extract(str(path), unzipdir=str(Path(tmp) / "u"))
        n_bytes = (Path(unzipdir) / "resources" / "green.bin").stat().st_size
        gbs = crc_throughput(fmu_source_dir() / "src", n_bytes)
        runs = {}
        for k in (1, 4):
            out = subprocess.run([sys.executable, "-c", _CHILD, unzipdir, str(k)],
                                 check=True, capture_output=True, text=True)  # fmt: skip
            runs[k] = json.loads(out.stdout.strip().splitlines()[-1])
    first = runs[4]["instantiate_s"][0]
    print(f"matrix {green.rail.shape[0]} x {green.rail.shape[1]}, {precision} weights, resource "
          f"{n_bytes / 1e6:.1f} MB; load average {os.getloadavg()[0]:.2f}")
    print(f"CRC-32 (slicing by 8): {gbs:.2f} GB/s, {n_bytes / gbs / 1e9 * 1e3:.0f} ms for the "
          f"resource = {n_bytes / gbs / 1e9 / first * 100:.0f} % of the first instantiation")
    print(f"instantiate: first {first * 1e3:.0f} ms, further "
          f"{np.median(runs[4]['instantiate_s'][1:]) * 1e3:.2f} ms (shared weights)")
    for k in (1, 4):
        r = runs[k]
        print(f"{k} instance(s): VmRSS {r['rss_MB']:.0f} MB "
              f"({r['rss_MB'] - r['rss_before_MB']:.0f} MB above the process before)")


if __name__ == "__main__":
    main()
