"""The comparison harness: both solvers on the same trajectory samples, residual statistics,
the paper-style report (tables, ``residuals.json``, ``timeseries.csv``, Fig. 3 and residual plots)
and the benchmark."""
