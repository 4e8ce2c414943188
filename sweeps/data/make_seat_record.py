"""Writes sweeps/data/seat_record.csv: a synthetic seat-base record (12 s at 250 Hz, vertical and
fore-aft sums of seeded sines, with 1 s raised-cosine ramps). Run from the project root."""
import math
import random

random.seed(5)
lines = ["# Synthetic seat-base record for sweeps/measured.toml, made by sweeps/data/make_seat_record.py", "time_s,z_mps2,x_mps2"]
fz = [(1.5, 0.3), (3.0, 0.5), (4.5, 0.6), (7.0, 0.4), (11.0, 0.25)]
fx = [(0.8, 0.2), (2.2, 0.3), (5.5, 0.15)]
pz = [random.random() * 2 * math.pi for _ in fz]
px = [random.random() * 2 * math.pi for _ in fx]
for i in range(12 * 250 + 1):
    t = i / 250
    ramp = min(1.0, t / 1.0, (12 - t) / 1.0)
    w = 0.5 * (1 - math.cos(math.pi * max(0, min(1, ramp))))
    z = w * sum(a * math.sin(2 * math.pi * f * t + p) for (f, a), p in zip(fz, pz))
    x = w * sum(a * math.sin(2 * math.pi * f * t + p) for (f, a), p in zip(fx, px))
    lines.append(f"{t:.3f},{z:.6f},{x:.6f}")
open("sweeps/data/seat_record.csv", "w").write("\n".join(lines) + "\n")
