#!/usr/bin/env python3
"""dem against LAMMPS, side by side, on the same jammed packing.

Runs `dem bench` (which makes and caches the packing: the paper's preparation, N disks, radii
0.5-1.5 mm, area fraction ~0.85, in a box of four walls), writes the same packing as a LAMMPS
data file with an input for pair gran/hooke/history (k = 1e5 N/m, kt = 2e4 N/m, mu = 0.5,
fix nve/sphere disc, enforce2d, granular walls, dt = 2e-7 s), runs LAMMPS (`lmp`, Debian's
`lammps` package) if it is installed, and prints both costs in ns per particle-step and their
ratio. The two programs are run in turns, --repeat times each, and the fastest run of each is
compared (on a shared machine the fastest run is the least disturbed; the medians are printed
too). The packing LAMMPS gets is the one `dem bench` times, tiles included (N above 4000),
written by dem itself (`dem bench --packing-out FILE`).
Usage: benches/lammps/compare.py [--n 1950] [--steps 20000] [--repeat 3] [--dem PATH]
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

ap = argparse.ArgumentParser()
ap.add_argument("--n", type=int, default=1950)
ap.add_argument("--steps", type=int, default=20000)
ap.add_argument("--repeat", type=int, default=3)
ap.add_argument("--dem", default=None, help="the dem binary (default: $CARGO_TARGET_DIR/release/dem)")
args = ap.parse_args()

target = os.environ.get("CARGO_TARGET_DIR", os.path.join(os.path.dirname(__file__), "..", "..", "target"))
dem = args.dem or os.path.join(target, "release", "dem")
if not os.path.exists(dem):
    sys.exit(f"no dem binary at {dem}: build it with `cargo build --release` or pass --dem")


def dem_ns(law, steps=None, extra=()):
    out = subprocess.run([dem, "bench", "--n", str(args.n), "--threads", "1", "--steps", str(steps or args.steps),
                          "--repeat", "1", "--law", law, *extra], capture_output=True, text=True, check=True).stdout
    row = out.strip().splitlines()[-1].split()
    return float(row[4])


LAWS = ("linear-friction", "luding-friction")
work = tempfile.mkdtemp(prefix="dem-lammps-")
# The packing exactly as `dem bench` times it (tiles included), written by dem itself, so that
# LAMMPS runs the same disks (a short run is enough to make it).
packing = os.path.join(work, "packing.csv")
dem_ns(LAWS[0], steps=100, extra=("--packing-out", packing))
lines = open(packing).read().split()
lx, ly = map(float, lines[0].split(","))
disks = [tuple(map(float, l.split(","))) for l in lines[1:]]

with open(os.path.join(work, "packing.data"), "w") as f:
    f.write(f"dem packing, {len(disks)} disks\n\n{len(disks)} atoms\n1 atom types\n\n")
    f.write(f"0 {lx!r} xlo xhi\n0 {ly!r} ylo yhi\n-0.0015 0.0015 zlo zhi\n\nAtoms # sphere\n\n")
    for i, (x, y, r, m) in enumerate(disks, 1):
        # atom-ID atom-type diameter density x y z; density is replaced by the disc mass below.
        f.write(f"{i} 1 {2 * r!r} 1000.0 {x!r} {y!r} 0.0\n")
m_mean = sum(d[3] for d in disks) / len(disks)
gamma_n = 0.1 / (0.5 * m_mean)  # dem's 0.1 kg/s on the mean pair mass, as a rate (1/s)
with open(os.path.join(work, "in.dem"), "w") as f:
    f.write(f"""units si
dimension 2
boundary f f p
atom_style sphere
comm_modify vel yes
read_data packing.data
set type 1 density/disc 3.0
neighbor 1.5e-4 bin
neigh_modify delay 0 every 1 check yes
pair_style gran/hooke/history 1e5 2e4 {gamma_n!r} 0.0 0.5 1
pair_coeff * *
fix walls all wall/gran hooke/history 1e5 2e4 {gamma_n!r} 0.0 0.5 1 xplane 0.0 {lx!r}
fix walls2 all wall/gran hooke/history 1e5 2e4 {gamma_n!r} 0.0 0.5 1 yplane 0.0 {ly!r}
fix integrate all nve/sphere disc
fix plane all enforce2d
timestep 2e-7
thermo 10000
run {args.steps // 10}
run {args.steps}
""")

lmp = shutil.which("lmp") or shutil.which("lmp_serial")


def lammps_ns():
    log = subprocess.run([lmp, "-in", "in.dem", "-log", "log.lammps"], cwd=work, capture_output=True, text=True)
    if log.returncode != 0:
        sys.exit(f"LAMMPS failed ({work}):\n{log.stdout[-2000:]}\n{log.stderr[-2000:]}")
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", log.stdout)
    t, procs, steps, atoms = loops[-1]
    return float(t) / int(steps) / int(atoms) * 1e9


times = {law: [] for law in LAWS + ("lammps",)}
for r in range(args.repeat):
    for law in LAWS:
        times[law].append(dem_ns(law))
    if lmp:
        times["lammps"].append(lammps_ns())


def best(name):
    return min(times[name])


def median(name):
    t = sorted(times[name])
    return t[len(t) // 2]


print(f"N = {len(disks)} disks, {args.steps} steps, 1 thread, fastest (median) of {args.repeat} runs each, ns per particle-step")
print(f"dem    linear + friction (LAMMPS's model) {best('linear-friction'):7.1f} ({median('linear-friction'):.1f})")
print(f"dem    Luding + friction                  {best('luding-friction'):7.1f} ({median('luding-friction'):.1f})")
if not lmp:
    print("LAMMPS not installed (apt-get install lammps): no side-by-side figure")
    sys.exit(0)
print(f"LAMMPS gran/hooke/history                 {best('lammps'):7.1f} ({median('lammps'):.1f})")
print(f"ratio LAMMPS / dem: {best('lammps') / best('linear-friction'):.2f}x (same model), "
      f"{best('lammps') / best('luding-friction'):.2f}x (Luding + friction); "
      f"medians {median('lammps') / median('linear-friction'):.2f}x, {median('lammps') / median('luding-friction'):.2f}x")
