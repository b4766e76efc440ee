#!/usr/bin/python3
"""Populations on threads and ranks, side by side (docs/performance.md).

The same 400-fibre population (tests/data/population_small.toml with 400
fibres over the coarse slot flow) with 1 thread, 2 threads and 2 MPI ranks
of one thread each, in alternating rounds; each configuration's best round
in fibres per second and its ratio to one thread. The rows written must be
byte-identical, and are compared.

    bench/population_scaling.py [--fibreflow BINARY] [--rounds N]
"""
import argparse
import filecmp
import os
import shutil
import subprocess
import tempfile
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fibreflow", default=os.path.join(HERE, "build/release/apps/fibreflow"))
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    work = tempfile.mkdtemp()
    try:
        shutil.copy(os.path.join(HERE, "tests/data/population_lengths.csv"), work)
        text = open(os.path.join(HERE, "tests/data/population_small.toml")).read()
        with open(os.path.join(work, "pop.toml"), "w") as handle:
            handle.write(text.replace("count = 48", "count = 400"))
        env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
        configs = {
            "1 thread": [args.fibreflow, "population", "--threads", "1"],
            "2 threads": [args.fibreflow, "population", "--threads", "2"],
        }
        if shutil.which("mpirun"):
            configs["2 ranks x 1 thread"] = ["mpirun", "--oversubscribe", "-np", "2",
                                             args.fibreflow, "population", "--threads", "1"]
        best = {}
        for _ in range(args.rounds):
            for name, command in configs.items():
                out = os.path.join(work, name.replace(" ", "_"))
                shutil.rmtree(out, ignore_errors=True)
                start = time.perf_counter()
                subprocess.run(command + [os.path.join(work, "pop.toml"), "-o", out, "-q"],
                               check=True, env=env)
                best[name] = min(best.get(name, float("inf")), time.perf_counter() - start)
        first = os.path.join(work, "1_thread", "fibres.csv")
        for name in configs:
            other = os.path.join(work, name.replace(" ", "_"), "fibres.csv")
            if not filecmp.cmp(first, other, shallow=False):
                raise SystemExit(f"population_scaling: {name} wrote other rows")
        print(f"| configuration | best of {args.rounds} (s) | fibres/s | speed-up over 1 thread |")
        print("| --- | --- | --- | --- |")
        for name, t in best.items():
            print(f"| {name} | {t:.2f} | {400 / t:.0f} | {best['1 thread'] / t:.2f} |")
        print("(fibres.csv byte-identical across the configurations)")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
