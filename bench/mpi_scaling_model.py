#!/usr/bin/env python3
"""A farm scaling model for distributed bakes (docs/distributed.md, issue 16).

Reads the --report JSON of a bake run on several ranks of one thread each, e.g.
  mpirun --oversubscribe --allow-run-as-root -np 2 build/bin/nimbus bake scenes/level/level.json \
      -o /tmp/l.nprobe --spacing 0.5 --sparse --levels 0 --error-points 0 --threads 1 --report /tmp/l.json
and predicts the wall time of the same bake, and of one SCALE times larger (a level tiled
SCALE times: every per-probe cost and byte times SCALE), on 1 to 64 ranks of one thread each:

  T(N) = S + sum over stages of [ C_s / N * imbalance + B_s (N - 1) / N / bandwidth + (N - 1) latency ]

with C_s a stage's compute (its ranks' seconds, summed), B_s its bytes exchanged, the
imbalance the measured worst rank over the mean, and S the rest of the bake's wall time:
what every rank does in full (the gradients' keep measure, the residual, the gather, dilation).
The exchange is MPI_Allgatherv (a ring: each rank receives the others' shares once).

  bench/mpi_scaling_model.py FULL.json --tiled SMALL0.json LARGE0.json

predicts a larger level from measurements of it instead of SCALE: LARGE0 is a pass-0-only bake
(--bounces 0 --gradients none) of the large level (bench/tile_level.py), SMALL0 the same of
FULL's level. The large level's pass 0 and the work every rank does after it are LARGE0's,
measured; the later stages are FULL's scaled by the probe ratio, and so is the rest of the
serial work (FULL's less SMALL0's).
"""
import json
import sys


def stages_of(report):
    out = []
    for k, e in enumerate(report["exchanges"]):
        secs = [r["stages"][k]["seconds"] for r in report["ranks"]]
        out.append((e["stage"], sum(secs), max(secs) / (sum(secs) / len(secs)) if sum(secs) > 0 else 1.0, e["bytes"]))
    return out


def serial_of(report):
    # The bake's wall time less its stages' (their slowest rank's; the exchanges are in the rest, and small).
    n = len(report["exchanges"])
    return report["seconds"] - sum(max(r["stages"][k]["seconds"] for r in report["ranks"]) for k in range(n))


report = json.load(open(sys.argv[1]))
bandwidth = 10e9 / 8          # bytes/s: 10 Gbit/s
latency = 20e-6               # s per ring step
stages = stages_of(report)
serial = serial_of(report)
compute = sum(c for _, c, _, _ in stages)
bytes_total = sum(b for _, _, _, b in stages)
imbalance = max(i for _, _, i, _ in stages)
print(f"measured on {len(report['ranks'])} ranks: {report['probes']['baked']} probes, compute {compute:.1f} s "
      f"(1 thread), exchanged {bytes_total / 1e6:.1f} MB, rest of the bake {serial:.1f} s, worst imbalance {imbalance:.3f}")
if "--tiled" in sys.argv:
    small0 = json.load(open(sys.argv[sys.argv.index("--tiled") + 1]))
    large0 = json.load(open(sys.argv[sys.argv.index("--tiled") + 2]))
    ratio = large0["probes"]["baked"] / report["probes"]["baked"]
    first = {name: (c, i, b) for name, c, i, b in stages_of(large0)}
    scaled = []
    for name, c, i, b in stages:
        if name == "pass 0":
            c0, i0, b0 = first["pass 0"]
            scaled.append((name, c0, i0, b0))  # measured on the large level
        else:
            scaled.append((name, c * ratio, i, b * ratio))
    measured_pass0 = first["pass 0"][0] / (stages[0][1] * ratio)
    serial = serial_of(large0) + (serial - serial_of(small0)) * ratio
    stages = scaled
    scale = 1.0
    print(f"tiled: {large0['probes']['baked']} probes ({ratio:.1f}x); pass 0 measured at {first['pass 0'][0]:.1f} s "
          f"({measured_pass0:.2f}x the small level's per probe), its rest {serial_of(large0):.1f} s; predicted rest {serial:.1f} s; "
          f"{sum(b for _, _, _, b in stages) / 1e6:.0f} MB a bake")
else:
    scale = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    print(f"scale {scale:g}: {report['probes']['baked'] * scale:.0f} probes, {bytes_total * scale / 1e6:.0f} MB a bake")
print("| ranks | predicted wall | speed-up | compute | exchange | rest (every rank) |")
print("|---|---|---|---|---|---|")
t1 = None
for n in (1, 2, 4, 8, 16, 32, 64):
    c = sum(cs * scale / n * (imb if n > 1 else 1.0) for _, cs, imb, _ in stages)
    x = sum(b * scale * (n - 1) / n / bandwidth + (n - 1) * latency for _, _, _, b in stages) if n > 1 else 0.0
    s = serial * scale
    t = c + x + s
    t1 = t1 or t
    print(f"| {n} | {t:.1f} s | {t1 / t:.1f}x | {c:.1f} s | {x:.2f} s | {s:.1f} s |")
