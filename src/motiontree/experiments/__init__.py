"""Headless experiments reproducing the paper's evaluation, CSV first, plots from the CSVs.

- ``tree_size``: mean tree size per strategy and frame interval (the paper's Fig. 9);
- ``positions``: the future root positions held in the tree at one frame (Fig. 10);
- ``versatile``: how the avatar passes low obstacles (Fig. 11);
- ``record_stats``: choice statistics for strategies 3 and 4 from recorded runs;
- ``navigation``: the recorded navigation, its replay and the calibration they share;
- ``common``: navigation, statistics and calibration resolved for a command, the machine
  description and the configuration JSON written next to each CSV;
- ``figures``: every plot (matplotlib, Agg), drawn from saved CSVs;
- ``suite``: all of them as ``docs/EXPERIMENTS.md`` reports them;
- ``evaluate`` (with ``baselines``, ``metrics``, ``evaluate_plots``): beyond the paper, whether
  look-ahead helps on benchmark maps (``motiontree evaluate``).

The paper's experiments take their defaults from ``config``; ``motiontree experiment ...`` is
their command line and ``docs/EXPERIMENTS.md`` their report.
"""
