#!/usr/bin/python3
"""Tests of compare_results.py on a stored reference (ctest examples.compare_results).

    test_compare_results.py REFERENCE.json

Takes a reference with a time series (a slot run: a contact, lengths, angles
and times) and checks that the comparison passes it against itself and
against values moved by half their tolerance, and fails, naming the value,
when one is moved by twice its tolerance, a string changes, or a value is
missing or added.
"""

import copy
import io
import json
import sys
import unittest
from pathlib import Path

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, str(Path(__file__).resolve().parent))
import compare_results  # noqa: E402

REFERENCE = None  # set from the command line


def moved(reference, key, fraction):
    """A copy of reference with values[key] moved by fraction of its tolerance."""
    results = copy.deepcopy(reference)
    want = reference["values"][key]
    atol, rtol, _ = compare_results.tolerance(key, reference["scales"])
    results["values"][key] = want + fraction * (atol + rtol * abs(want))
    return results


class CompareResults(unittest.TestCase):

    def compare(self, results):
        out = io.StringIO()
        failures = compare_results.compare(REFERENCE, results, out)
        return failures, out.getvalue()

    def numeric_keys(self):
        keys = [k for k, v in REFERENCE["values"].items() if compare_results.is_number(v)]
        self.assertTrue(any(k.startswith("time_series.csv[") and k.endswith("_m") for k in keys))
        self.assertTrue(any(k.endswith("_rad") for k in keys))
        self.assertTrue(any(k == "summary.json:contact.time_s" for k in keys))
        return keys

    def test_a_reference_agrees_with_itself(self):
        failures, text = self.compare(copy.deepcopy(REFERENCE))
        self.assertEqual(failures, 0, text)
        self.assertIn("0 differ", text)

    def test_half_a_tolerance_passes_and_twice_fails(self):
        for key in self.numeric_keys():
            failures, text = self.compare(moved(REFERENCE, key, 0.5))
            self.assertEqual(failures, 0, text)
            failures, text = self.compare(moved(REFERENCE, key, 2.0))
            self.assertEqual(failures, 1, key)
            self.assertIn(f"DIFFERS {key}: ", text)
            self.assertIn("allowed", text)

    def test_a_changed_string_fails(self):
        results = copy.deepcopy(REFERENCE)
        results["values"]["summary.json:contact.outcome"] = "corner"
        failures, text = self.compare(results)
        self.assertEqual(failures, 1, text)
        self.assertIn("DIFFERS summary.json:contact.outcome", text)

    def test_a_number_for_a_string_fails(self):
        results = copy.deepcopy(REFERENCE)
        results["values"]["summary.json:status"] = 1
        self.assertEqual(self.compare(results)[0], 1)

    def test_missing_and_added_values_fail(self):
        results = copy.deepcopy(REFERENCE)
        del results["values"]["summary.json:contact.time_s"]
        results["values"]["summary.json:something_new"] = 1.0
        failures, text = self.compare(results)
        self.assertEqual(failures, 2, text)
        self.assertIn("missing from the results", text)
        self.assertIn("not in the reference", text)

    def test_a_unit_without_a_rule_is_refused(self):
        with self.assertRaises(KeyError):
            compare_results.tolerance("time_series.csv[3].tension_N", REFERENCE["scales"])


if __name__ == "__main__":
    with open(sys.argv.pop(1)) as f:
        REFERENCE = json.load(f)
    unittest.main()
