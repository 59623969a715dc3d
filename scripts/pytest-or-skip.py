#!/usr/bin/env python3
"""Runs pytest on the given directory; exits 77 (ctest: skipped) with the reason when pytest
or a package the tests import is not installed (scripts/setup.sh installs them)."""
import importlib.util
import sys

NEEDED = ["pytest", "numpy", "jsonschema", "hypothesis", "h5py", "matplotlib"]
missing = [m for m in NEEDED if importlib.util.find_spec(m) is None]
if missing:
    print(f"skipped: {sys.executable} lacks {', '.join(missing)} (run scripts/setup.sh)")
    sys.exit(77)
import pytest  # noqa: E402

sys.exit(pytest.main(["-q", "-p", "no:cacheprovider", *sys.argv[1:]]))
