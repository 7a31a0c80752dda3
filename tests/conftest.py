"""Every test directory imports the shared command-line helpers of `cli_runs.py` from here."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
