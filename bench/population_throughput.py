#!/usr/bin/python3
"""Population throughput (docs/performance.md#populations): fibres per second
of the two pulps the throughput target names, on 2 threads and on 2 MPI
ranks of one thread each, side by side in one run.

- nylon: the thesis's nylon fibre (examples/slot/nylon_straight.toml),
  straight, first-contact rule, the thesis slot, flux-weighted heights over
  the whole channel, orientations uniform;
- kraft: the example pulp (examples/population/kraft_pulp.toml) as it is.

Each configuration runs COUNT fibres (default 20000 of each, so that
mpirun's start, about 0.5 s, is a small part of the time);
the rows of the thread and rank runs must be byte-identical. Prints a
table with fibres per second, the time 100,000 nylon (50,000 kraft) fibres
would take at that rate, and the ranks' rate over the threads'.

    bench/population_throughput.py [--fibreflow BINARY] [--nylon N] [--kraft N]
"""
import argparse
import filecmp
import os
import shutil
import subprocess
import tempfile
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def nylon_case(count, cache):
    text = open(os.path.join(HERE, "examples/slot/nylon_straight.toml")).read()
    text = text.replace('cache_file = "slot_flow.flow.vtk"', f'cache_file = "{cache}"')
    text = text.split("[output]")[0]
    return text + f"""
[population]
count = {count}
seed = 2026
rule = "first-contact"

[population.feed]
heights = "flux"
orientation = "uniform"
"""


def kraft_case(count, cache):
    text = open(os.path.join(HERE, "examples/population/kraft_pulp.toml")).read()
    text = text.replace('cache_file = "../slot/slot_flow.flow.vtk"', f'cache_file = "{cache}"')
    return text.replace("count = 4000", f"count = {count}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fibreflow", default=os.path.join(HERE, "build/release/apps/fibreflow"))
    parser.add_argument("--nylon", type=int, default=20000)
    parser.add_argument("--kraft", type=int, default=20000)
    args = parser.parse_args()
    work = tempfile.mkdtemp()
    cache = os.path.join(HERE, "examples/slot/slot_flow.flow.vtk")
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    try:
        cases = {"nylon": (nylon_case(args.nylon, cache), args.nylon, 100000),
                 "kraft": (kraft_case(args.kraft, cache), args.kraft, 50000)}
        configs = {"2 threads": [args.fibreflow, "population", "--threads", "2"]}
        if shutil.which("mpirun"):
            configs["2 ranks x 1 thread"] = ["mpirun", "--oversubscribe", "-np", "2",
                                             args.fibreflow, "population", "--threads", "1"]
        print("| pulp | configuration | fibres | wall (s) | fibres/s | target count in | "
              "ranks / threads |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
        for name, (text, count, target) in cases.items():
            path = os.path.join(work, name + ".toml")
            with open(path, "w") as handle:
                handle.write(text)
            rates = {}
            for config, command in configs.items():
                out = os.path.join(work, f"{name}_{config.replace(' ', '_')}")
                start = time.perf_counter()
                subprocess.run(command + [path, "-o", out, "-q"], check=True, env=env)
                wall = time.perf_counter() - start
                rates[config] = count / wall
                ratio = rates[config] / rates["2 threads"]
                print(f"| {name} | {config} | {count} | {wall:.1f} | {rates[config]:.0f} | "
                      f"{target / rates[config]:.0f} s for {target} | {ratio:.2f} |", flush=True)
            outs = [os.path.join(work, f"{name}_{c.replace(' ', '_')}", "fibres.csv")
                    for c in configs]
            for other in outs[1:]:
                if not filecmp.cmp(outs[0], other, shallow=False):
                    raise SystemExit(f"population_throughput: {name}: ranks and threads differ")
        print("(fibres.csv byte-identical between threads and ranks)")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
