"""Benchmark runners that reproduce the paper's tables and figures (spec §10). Pure: no ROS.

Each runner returns records (one dict per run) and writes a markdown table and PNG figures under an
output folder (default docs/). Runtimes are wall-clock seconds on this machine; the paper's are MATLAB
seconds on a Xeon Gold 6226, so only ratios between algorithms compare.
"""
