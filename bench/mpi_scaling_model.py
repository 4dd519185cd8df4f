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
"""
import json
import sys

report = json.load(open(sys.argv[1]))
scale = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
bandwidth = 10e9 / 8          # bytes/s: 10 Gbit/s
latency = 20e-6               # s per ring step
stages = []
for k, e in enumerate(report["exchanges"]):
    secs = [r["stages"][k]["seconds"] for r in report["ranks"]]
    stages.append((e["stage"], sum(secs), max(secs) / (sum(secs) / len(secs)) if sum(secs) > 0 else 1.0, e["bytes"]))
# The stages' wall time: their slowest rank's (the exchanges are in the rest, and small).
distributed_wall = sum(max(r["stages"][k]["seconds"] for r in report["ranks"]) for k in range(len(stages)))
serial = report["seconds"] - distributed_wall
compute = sum(c for _, c, _, _ in stages)
bytes_total = sum(b for _, _, _, b in stages)
imbalance = max(i for _, _, i, _ in stages)
print(f"measured on {len(report['ranks'])} ranks: {report['probes']['baked']} probes, compute {compute:.1f} s "
      f"(1 thread), exchanged {bytes_total / 1e6:.1f} MB, rest of the bake {serial:.1f} s, worst imbalance {imbalance:.3f}")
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
