"""Headless drivers of the pure models (no ROS): the batch engine, many runs in parallel, the
fault report, the benchmarks, and robots driving to fixed goals (Figs. 12, 13)."""
