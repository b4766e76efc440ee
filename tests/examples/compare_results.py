#!/usr/bin/python3
"""Compare an example's results with its stored reference results.

    compare_results.py REFERENCE.json RESULTS.json

Both files are written by tests/examples/run_example.py: {"example", "command",
"scales", "values"}, where "values" maps a key naming where a value came from
to the value, e.g.

    "time_series.csv[75].X_m"         row 75, column X_m of time_series.csv
    "summary.json:contact.time_s"     a field of summary.json
    "fibres.csv[3].outcome"           a population's fibre 3

Strings and booleans must be equal. A number passes when

    |actual - reference| <= atol + rtol * |reference|

with atol and rtol from the first rule of RULES below that matches its key;
"scales" (the case's fibre length, integrator and bisection tolerances) are
read from the reference, so that editing an example cannot loosen its own
comparison. Every value that differs is printed with the difference and what
was allowed; exit status 0 when all agree, 1 otherwise, 2 for unusable input.
Python 3 standard library only.
"""

import json
import math
import re
import sys

# ---- tolerances --------------------------------------------------------------
#
# On one machine the runs are deterministic: the same binary on the same CPU
# writes the same bytes (test cli.deterministic_and_kill_safe), so a tolerance
# only has to cover other machines. There results differ in rounding: the
# fibre's assembly loops run as an AVX2 + FMA clone or as a generic x86-64 one,
# chosen by the CPU (src/fibre/modal_arc_model.cpp), and libm may differ. An
# adaptive integrator turns such a difference into one of the size of its own
# per-step error bound wherever a step is accepted on one machine and rejected
# on the other, and the bound is atol + rtol |y| on the scaled state: lengths
# in fibre lengths L, angles in radians (docs/numerics.md#the-scaled-state).
#
# Measured against the release build on an AVX2 machine that wrote the
# references, over every example's whole time series and 400 fibres of the
# pulp, for two other builds: the generic clone with a libm without FMA
# (GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA: a machine without AVX2), and
# the ci preset's build (-O2 under ASan and UBSan, which inlines and
# contracts differently). The thesis cases (relative_tolerance 1e-8,
# absolute 1e-11) agree to 1e-14 L. The slot cases (measured at 1e-6, 1e-9), whose
# fibres slide along a wall before they touch it, differ by up to 8.4 times
# the per-step bound (eta_1 of slot/nylon_straight just before its contact).
# The pulp's fibres, followed for up to 2000 steps to their decision, differ
# by a median of 0.03 times the bound and, but for one, at most 9 times;
# that one, fibre 21 (tested), has a deflection that changes fast as it
# leaves the domain, and differs there by 12 and 28 times. No outcome
# changed. A factor of 300 on the bound leaves a margin of 10 over the worst
# of them; it allows about 3e-7 L on the thesis deflections and
# 3e-5 L + 3e-4 |y| on the slot trajectories at the default tolerances
# (1e-6, 1e-7; docs/numerics.md#default-tolerances), below any change of the
# physics worth a test (a changed law, flow or model moves them by 1e-3 and
# more; the slot flow itself is checked to 1e-9 by the population's fluxes).
INTEGRATOR_FACTOR = 300.0

# Contact times are bisected to 1e-9 s (docs/slot.md#contact); 10 times that,
# plus the trajectory's relative tolerance, which moves the contact with it.
# Output times are exact multiples of the output interval.
TIME_ATOL_S = 1.0e-8

# Numbers that are not integrated (the inputs echoed, the draws of a population,
# the solved slot flow's fluxes, passage ratios, counts, scan heights) were
# identical in the measurement above; elsewhere (another libm, Eigen or
# compiler) they may differ by the rounding of some operations. 1e-9
# is a wide margin that still catches any changed draw, count or flow; 1e-15
# absolute accepts a rounding residue where the exact value is 0 (a Wilson
# interval's end at zero entering fibres prints as 3.3e-16).
COMPUTED_RTOL = 1.0e-9
COMPUTED_ATOL = 1.0e-15


def trajectory_tolerance(key, scales):
    """A value of an integrated trajectory: the integrator's bound, by unit."""
    rtol = INTEGRATOR_FACTOR * scales["relative_tolerance"]
    atol = INTEGRATOR_FACTOR * scales["absolute_tolerance"]
    name = re.sub(r"\[\d+\]$", "", key)  # a component of a point: wall_point_m[1]
    if name.endswith("_m_s"):  # a velocity, integrated in units of L / tau_n
        return atol * scales["velocity_scale_m_s"], rtol, "trajectory velocity"
    if name.endswith("_s"):  # a time
        return TIME_ATOL_S, rtol, "trajectory time"
    if name.endswith("_m"):  # a length, measured in fibre lengths L
        return atol * scales["fibre_length_m"], rtol, "trajectory length"
    if name.endswith("_rad"):  # an angle, in radians
        return atol, rtol, "trajectory angle"
    if name.endswith("over_length"):  # a length already over L
        return atol, rtol, "trajectory length / L"
    if name.endswith("streamline"):  # a flux over the slot's, of a trajectory's point
        return atol, rtol, "trajectory streamline"
    raise KeyError(f"{key}: no tolerance rule for this unit (add one in {__file__})")


def bisection_tolerance(key, scales):
    # H_fcrit (the highest height that entered) and the lowest passing height
    # are the ends of the last bracket of a bisection to bisection_tolerance_m.
    # A trial at a height within rounding of the threshold may decide the
    # other way on another machine; the bisection then ends in a neighbouring
    # bracket, at most one tolerance away. Plus a trajectory length, for the
    # threshold itself.
    atol = scales["bisection_tolerance_m"] + (
        INTEGRATOR_FACTOR * scales["absolute_tolerance"] * scales["fibre_length_m"])
    return atol, INTEGRATOR_FACTOR * scales["relative_tolerance"], "critical height"


def computed_tolerance(key, scales):
    return COMPUTED_ATOL, COMPUTED_RTOL, "computed"


# The first rule whose pattern matches (re.search) a key applies.
RULES = [
    (r"(critical_height_m|lowest_passing_height_m)$", bisection_tolerance),
    # A run's time series and what the summary says of its trajectory.
    (r"^time_series\.csv\[|^summary\.json:(contact|largest_deflection|end_state|last_output)\.",
     trajectory_tolerance),
    # Columns of a population's or sweep's table that come from a trajectory.
    (r"\.(decision_time_s|max_deflection_over_length|end_X_m|end_Y_m|end_phi_rad|"
     r"arrival_height_m|arrival_streamline)$",
     trajectory_tolerance),
    (r"", computed_tolerance),
]


def tolerance(key, scales):
    for pattern, rule in RULES:
        if re.search(pattern, key):
            return rule(key, scales)
    raise AssertionError("the last rule matches every key")


def is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def compare(reference, results, out=sys.stdout):
    """Prints every difference; returns the number of values that differ."""
    scales = reference["scales"]
    expected, actual = reference["values"], results["values"]
    failures = 0
    worst = (0.0, None)  # (difference / allowed, key) of the closest call
    for key, want in expected.items():
        if key not in actual:
            print(f"DIFFERS {key}: reference {want!r}, missing from the results", file=out)
            failures += 1
            continue
        got = actual[key]
        if is_number(want) and is_number(got):
            atol, rtol, rule = tolerance(key, scales)
            allowed = atol + rtol * abs(want)
            difference = abs(got - want)
            if not difference <= allowed:  # also catches NaN
                relative = difference / abs(want) if want else math.inf
                print(f"DIFFERS {key}: reference {want!r}, actual {got!r}, difference "
                      f"{difference:.3g} ({relative:.3g} relative), allowed {allowed:.3g} "
                      f"({rule}: {atol:.3g} + {rtol:.3g} |reference|)", file=out)
                failures += 1
            elif allowed > 0 and difference / allowed > worst[0]:
                worst = (difference / allowed, key)
        elif type(got) is not type(want) or got != want:
            print(f"DIFFERS {key}: reference {want!r}, actual {got!r}", file=out)
            failures += 1
    for key in actual:
        if key not in expected:
            print(f"DIFFERS {key}: actual {actual[key]!r}, not in the reference "
                  "(regenerate the references: tools/update_example_references.sh)", file=out)
            failures += 1
    summary = f"{len(expected)} values compared, {failures} differ"
    if worst[1] is not None:
        summary += f"; closest to its tolerance: {worst[1]} at {worst[0]:.2g} of it"
    print(summary, file=out)
    return failures


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    try:
        with open(argv[1]) as f:
            reference = json.load(f)
        with open(argv[2]) as f:
            results = json.load(f)
    except (OSError, ValueError) as error:
        print(f"compare_results.py: {error}", file=sys.stderr)
        return 2
    return 1 if compare(reference, results) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
